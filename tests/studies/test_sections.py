"""The report's stability sections: the continuous analysis, and the digital loop's designs where run."""

import pytest

from exo_pin.controllers.tuning import digital_report
from exo_pin.leg.model import load_subject
from exo_pin.sampling import DigitalLoop
from exo_pin.stability.continuous import stability_report
from exo_pin.studies.sections import digital_section, stability_section


@pytest.fixture(scope="module")
def reports():
    robot = load_subject(geometry=False, actuators="default")
    st = stability_report(robot, rate_hz=1000.0, samples=32)
    return st, digital_report(robot, 1000.0, DigitalLoop())


def test_the_paper_section_alone_without_a_digital_study(reports):
    st, _ = reports
    text = "\n".join(stability_section(st))
    assert "Routh" in text and "digital loop" not in text


def test_the_digital_section_has_every_joint_and_its_margins(reports):
    st, d = reports
    text = "\n".join(stability_section({**st, "digital": d}))
    assert "### The digital loop" in text and "1 tick(s) of delay" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len([r for r in rows if r.count("|") == 12]) == 7
    for j in d["joints"]:  # every design meets its floors at both ends of the inertia range
        for side in ("margins_light", "margins_heavy"):
            assert j[side]["gain_margin"] >= d["gain_margin_floor"] * 0.98
            assert j[side]["phase_margin_deg"] >= d["phase_margin_floor_deg"] - 1.0
            assert j[side]["spectral_radius"] < 1.0
        assert j["min_rate_hz"] < 1000.0
    assert "\n".join(digital_section(d)) in text
