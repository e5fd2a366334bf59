"""exo_pin.sampling: the digital loop's setting, the encoder's count and the velocity estimate's filter."""

import math

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.sampling import DigitalLoop, quantise, velocity_filter_coefficient
from exo_pin.sim.firmware import Firmware


def test_quantise_is_the_nearest_count():
    q = np.linspace(-3.0, 3.0, 10001)
    delta = 2 * math.pi / 2 ** 17
    qm = quantise(q, 17)
    assert np.allclose(qm / delta, np.round(qm / delta), atol=1e-9)  # whole counts
    assert np.abs(qm - q).max() <= delta / 2 + 1e-15
    assert quantise(q, None) is q


def test_velocity_filter_is_the_exact_first_order_lowpass():
    rate, f = 1000.0, 50.0
    a = velocity_filter_coefficient(f, rate)
    assert a == pytest.approx(math.exp(-2 * math.pi * f / rate))
    fw = Firmware(DigitalLoop(delay_ticks=0, encoder_bits=None, velocity_filter_hz=f), rate)
    fw.measure(np.zeros(1), np.zeros(1))  # at rest: the filter holds 0
    # a ramp of slope 2 rad/s from tick 1: the difference is 2 at once, the estimate 2 (1 - a^k)
    est = [fw.measure(np.array([2.0 * k / rate]), np.zeros(1))[1][0] for k in range(1, 40)]
    assert np.allclose(est, [2.0 * (1 - a ** k) for k in range(1, 40)], rtol=1e-12)
    raw = Firmware(DigitalLoop(0, None, math.inf), rate)
    raw.measure(np.zeros(1), np.zeros(1))
    assert raw.measure(np.array([0.003]), np.zeros(1))[1][0] == pytest.approx(3.0)


def test_bad_settings_are_refused_naming_the_option():
    for kwargs, option in (({"delay_ticks": -1}, "--delay-ticks"), ({"delay_ticks": 1.5}, "--delay-ticks"),
                           ({"encoder_bits": 0}, "--encoder-bits"), ({"velocity_filter_hz": 0.0}, "--velocity-filter-hz")):
        with pytest.raises(ExoPinError, match=option):
            DigitalLoop(**kwargs)


def test_firmware_settings_take_numpy_integers_and_refuse_the_unsensible():
    from exo_pin.sampling import MAX_DELAY_TICKS, MIN_ENCODER_BITS

    loop = DigitalLoop(np.int64(2), np.int32(17), np.int64(200))
    assert (loop.delay_ticks, loop.encoder_bits, loop.velocity_filter_hz) == (2, 17, 200.0)
    assert type(loop.delay_ticks) is int and loop == DigitalLoop(2, 17, 200.0)
    for kwargs, option in (({"delay_ticks": MAX_DELAY_TICKS + 1}, "--delay-ticks"), ({"delay_ticks": True}, "--delay-ticks"),
                           ({"encoder_bits": MIN_ENCODER_BITS - 1}, "--encoder-bits"), ({"encoder_bits": 1}, "--encoder-bits"),
                           ({"encoder_bits": 17.0}, "--encoder-bits"),
                           ({"velocity_filter_hz": "x" * 10 ** 6}, "--velocity-filter-hz")):
        with pytest.raises(ExoPinError, match=option) as err:
            DigitalLoop(**kwargs)
        assert err.value.option == option and len(str(err.value)) < 200  # never the unbounded value
    DigitalLoop(delay_ticks=10).check_rate(1000.0)  # 10 ms
    with pytest.raises(ExoPinError, match=r"--delay-ticks: 11 ticks are 11 ms at 1000 Hz; give 0-10"):
        DigitalLoop(delay_ticks=11).check_rate(1000.0)
    DigitalLoop(delay_ticks=1).check_rate(50.0)  # one tick at any rate
    DigitalLoop(delay_ticks=64).check_rate(1e5)  # at most 64 ticks at any rate (1000 would be 10 ms here)


def test_sampling_is_checked_once_and_a_digital_loop_takes_only_zoh():
    from exo_pin.sampling import SCHEMES, Sampling

    assert Sampling() == Sampling(1000.0, None, "implicit") and Sampling().label == "implicit"
    assert Sampling(np.int64(500)).rate_hz == 500.0 and type(Sampling(np.int64(500)).rate_hz) is float
    digital = Sampling(2000.0, DigitalLoop())
    assert (digital.scheme, digital.label, digital.period_s) == ("zoh", "digital", 5e-4)
    assert digital.digital_summary() == DigitalLoop().summary(2000.0) and Sampling().digital_summary() is None
    assert [Sampling(scheme=s).scheme for s in SCHEMES] == list(SCHEMES)
    for kwargs, match in (({"rate_hz": True}, r"^--control-rate: expected a number"),
                          ({"rate_hz": 0.0}, r"^--control-rate: must be > 0"),
                          ({"rate_hz": math.inf}, r"^--control-rate: must be finite"),
                          ({"scheme": "euler"}, r"^--scheme: expected one of implicit, explicit, zoh, radau, got 'euler'"),
                          ({"digital": DigitalLoop(), "scheme": "implicit"},
                           r"^--scheme: the digital loop is sampled \(zoh\); got --scheme implicit$"),
                          ({"digital": {"delay_ticks": 1}}, r"^digital: expected a DigitalLoop"),
                          ({"rate_hz": 100.0, "digital": DigitalLoop(delay_ticks=2)}, r"^--delay-ticks: 2 ticks are 20 ms")):
        with pytest.raises(ExoPinError, match=match):
            Sampling(**kwargs)
    with pytest.raises(AttributeError):
        digital.rate_hz = 1.0  # frozen: what was checked stays checked
    assert Sampling.of(None) == Sampling() and Sampling.of(digital) is digital
    with pytest.raises(ExoPinError, match=r"^sampling: expected a Sampling \(exo_pin.sampling\), got float 1000.0"):
        Sampling.of(1000.0)


def test_the_delay_a_torque_waits_is_the_digital_loops_or_none():
    from exo_pin.sampling import DigitalLoop, Sampling

    assert Sampling(1000.0).delay_ticks == 0
    assert Sampling(1000.0, DigitalLoop()).delay_ticks == DigitalLoop().delay_ticks
    assert Sampling(1000.0, DigitalLoop(delay_ticks=2)).delay_ticks == 2
