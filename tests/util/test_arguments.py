"""exo_pin.util.arguments: the entry points' checks refuse strings, bools, None and non-finite numbers by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.sampling import Sampling
from exo_pin.util.arguments import of_type, real


@pytest.mark.parametrize("value", ["1.8", True, None, math.nan, math.inf, [1.0]])
def test_real_refuses_what_is_not_a_finite_number(value):
    with pytest.raises(ExoPinError) as info:
        real("height_m", value)
    assert info.value.option == "height_m" and str(info.value).startswith("height_m: ")


@pytest.mark.parametrize("value, expected", [(1, 1.0), (np.float32(2.5), 2.5), (np.int64(3), 3.0)])
def test_real_takes_any_real_number_type(value, expected):
    out = real("x", value)
    assert out == expected and type(out) is float


def test_real_bounds():
    assert real("x", 0.0, 0.0) == 0.0
    with pytest.raises(ExoPinError, match="x: must be > 0, got 0"):
        real("x", 0, 0.0, lo_open=True)
    with pytest.raises(ExoPinError, match="x: must be <= 1, got 2"):
        real("x", 2, hi=1.0)
    with pytest.raises(ExoPinError, match="x: must be >= -1, got -2"):
        real("x", -2, -1.0)


def test_of_type():
    assert of_type("s", "a", str) == "a"
    with pytest.raises(ExoPinError, match="robot: expected a Robot, got NoneType None"):
        of_type("robot", None, int, "a Robot")
    with pytest.raises(ExoPinError, match="n: expected int or float, got str 'x'"):
        of_type("n", "x", (int, float))


def test_the_public_entry_points_refuse_by_name(robot):
    """The issue's list: each an ExoPinError naming the argument (none accepted, no AttributeError)."""
    import exo_pin
    from exo_pin.controllers import make_controller
    from exo_pin.motion.spec import reference_from_spec
    from exo_pin.sim.simulator import Plant

    cases = [(lambda: exo_pin.Subject(height_m="1.8", mass_kg=70), "height_m"),
             (lambda: exo_pin.Subject(height_m=True, mass_kg=70), "height_m"),
             (lambda: Plant(robot, noise_q=math.nan), "noise_q"),
             (lambda: Plant(robot, mass_scale=0), "mass_scale"),
             (lambda: make_controller("ctc", robot, sampling=Sampling(-1)), "--control-rate"),  # named as the CLI does
             (lambda: exo_pin.load_subject(None), "subject"),
             (lambda: reference_from_spec(123), "trajectory"),
             (lambda: reference_from_spec("paper:sequential:100", rate_hz=math.nan), "rate_hz"),
             (lambda: make_controller("ctc", None), "robot"),
             (lambda: make_controller(None, robot), "controller")]
    for build, name in cases:
        with pytest.raises(ExoPinError) as info:
            build()
        assert info.value.option == name, str(info.value)


def test_messages_never_show_an_unbounded_value():
    for value in ("x" * 10 ** 6, list(range(10 ** 5))):
        with pytest.raises(ExoPinError) as info:
            real("x", value)
        assert len(str(info.value)) < 200
        with pytest.raises(ExoPinError) as info:
            of_type("robot", value, int)
        assert len(str(info.value)) < 200


def test_numpy_integers_are_taken_wherever_a_rate_or_count_is(robot):
    """Issue 33: the API refused np.int64(1000) as "must be positive" (simulate's isinstance(int, float))."""
    from exo_pin.controllers import make_controller
    from exo_pin.motion.movements import paper_motion
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.sampling import DigitalLoop
    from exo_pin.sim.simulator import Plant, simulate

    full = paper_motion("simultaneous", 100.0, np.int64(1000))
    brief = Trajectory(full.t[:21], full.q[:21], full.qd[:21], full.qdd[:21])
    ctc = make_controller("ctc", robot, sampling=Sampling(np.int64(1000)))
    res = simulate(ctc, Plant(robot, seed=np.int64(3)), brief, sampling=Sampling(np.int64(1000)))
    assert res.control_rate_hz == 1000.0 and type(res.control_rate_hz) is float and not res.diverged
    loop = DigitalLoop(np.int64(1), np.int64(17), np.int64(200))
    res = simulate(ctc, Plant(robot), brief, sampling=Sampling(np.int32(1000), loop, scheme="zoh"), substeps=np.int16(5))
    assert res.digital["delay_ticks"] == 1 and res.digital["velocity_filter_hz"] == 200.0


def test_none_is_reported_as_none(robot):
    """Issue 33: q=None was reported as "got q (1,)" (np.asarray(None) is a nan of one element)."""
    from exo_pin.controllers import Reference, make_controller

    ctc = make_controller("ctc", robot)
    z = np.zeros(7)
    with pytest.raises(ExoPinError, match=r"controller: expected vectors of shape \(7,\), got q None$"):
        ctc.compute(0.0, None, z, Reference(z, z, z))
    with pytest.raises(ExoPinError, match=r"got v None, ref.qdd None$"):
        ctc.compute(0.0, z, None, Reference(z, z, None))
    with pytest.raises(ExoPinError, match="ref: expected a Reference"):
        ctc.compute(0.0, z, z, None)
