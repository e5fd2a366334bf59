"""exo_pin.sim.firmware: the torques in flight, held delay ticks late."""


import numpy as np

from exo_pin.leg.model import load_urdf
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import DigitalLoop
from exo_pin.sim.firmware import Firmware

ONE_JOINT = """<robot name="one"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="1000" velocity="100"/></joint></robot>"""
# A vertical axis: no gravity torque; inertia about the axis 1e-3 + 1.0 * 0.1^2 = 0.011 kg m^2 plus the armature.


def one_joint(armature: float):
    return load_urdf(ONE_JOINT, armature=armature, geometry=False)


def still(value: float, duration: float = 0.3, rate: float = 1000.0) -> Trajectory:
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    z = np.zeros((t.size, 1))
    return Trajectory(t, z + value, z, z)


def test_hold_applies_each_torque_delay_ticks_late():
    fw = Firmware(DigitalLoop(delay_ticks=2, encoder_bits=None, velocity_filter_hz=None), 1000.0)
    out = [fw.hold(np.array([float(k)]))[0] for k in range(1, 7)]
    assert out == [1.0, 1.0, 1.0, 2.0, 3.0, 4.0]  # a running loop: the first torque held for two ticks
