"""exo_pin.sim.firmware: the torques in flight, held delay ticks late."""

import numpy as np

from exo_pin.sampling import DigitalLoop
from exo_pin.sim.firmware import Firmware


def test_hold_applies_each_torque_delay_ticks_late():
    fw = Firmware(DigitalLoop(delay_ticks=2, encoder_bits=None, velocity_filter_hz=None), 1000.0)
    out = [fw.hold(np.array([float(k)]))[0] for k in range(1, 7)]
    assert out == [1.0, 1.0, 1.0, 2.0, 3.0, 4.0]  # a running loop: the first torque held for two ticks
