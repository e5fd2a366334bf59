"""Fixtures of the closed-loop tests."""

import pytest

import exo_pin


@pytest.fixture(scope="module")
def thirty_legs():
    from exo_pin.paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB

    return [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False)
            for h in TABLE2_HEIGHTS_IN for w in TABLE2_WEIGHTS_LB][:30]
