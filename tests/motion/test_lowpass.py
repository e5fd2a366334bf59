"""OpenSim's coordinate low-pass (exo_pin.motion.lowpass): against OpenSim's own Storage filter, and its response."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.labfiles import storage_table
from exo_pin.motion.lowpass import lowpass, lowpass_derive


def _signal(n=240, rate=120.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    return t, np.sin(2 * np.pi * 1.1 * t) + 0.3 * np.sin(2 * np.pi * 9 * t) + 0.02 * rng.standard_normal(n) + 0.5 * t


def test_the_filter_is_opensims_storage_pad_and_lowpass_iir(tmp_path):
    osim = pytest.importorskip("opensim", reason="the opensim package (the test extra) runs OpenSim's own filter")
    t, y = _signal()
    src = tmp_path / "y.sto"
    rows = "".join(f"{a:.10f}\t{b:.12f}\n" for a, b in zip(t, y))
    src.write_text(f"y\nversion=1\nnRows={t.size}\nnColumns=2\ninDegrees=no\nendheader\ntime\ty\n{rows}")
    store = osim.Storage(str(src))
    store.pad(store.getSize() // 2)  # what InverseDynamicsTool does before lowpassIIR
    store.lowpassIIR(6.0)
    store.printToFile(str(tmp_path / "f.sto"), "w")
    theirs = storage_table(tmp_path / "f.sto")
    _, ours = lowpass(t, y, 6.0)
    # measured 4e-8 of a 2.8 peak-to-peak signal (the two start the recursion differently; the pad absorbs it)
    np.testing.assert_allclose(ours, np.interp(t, theirs.t, theirs.read("y")), atol=1e-6)


def test_the_response_is_a_third_order_butterworth_applied_twice():
    t = np.arange(2000) / 200.0
    for f in (3.0, 6.0, 12.0):  # the bilinear 3rd-order Butterworth's |H|^2 (forward and backward: squared)
        gain = 1 / (1 + (np.tan(np.pi * f / 200.0) / np.tan(np.pi * 6.0 / 200.0)) ** 6)
        _, out = lowpass(t, np.sin(2 * np.pi * f * t), 6.0)
        amp = np.sqrt(2 * np.mean(out[400:-400] ** 2))
        assert amp == pytest.approx(gain, rel=1e-3)


def test_derivatives_of_a_slow_motion_and_a_nonuniform_record():
    t = np.arange(301) / 100.0
    y, dy, ddy = lowpass_derive(t, np.sin(2 * np.pi * t), 6.0)
    w = 2 * np.pi
    np.testing.assert_allclose(dy, w * np.cos(w * t), atol=2e-3 * w)
    np.testing.assert_allclose(ddy[20:-20], -w ** 2 * np.sin(w * t[20:-20]), atol=1e-2 * w ** 2)
    jitter = t + np.r_[0, 0.002 * np.sin(np.arange(1, t.size - 1)), 0]
    y2, dy2, _ = lowpass_derive(jitter, np.sin(w * jitter), 6.0)  # resampled at its smallest step, as OpenSim does
    np.testing.assert_allclose(y2, np.sin(w * jitter), atol=1e-3)
    assert y2.shape == jitter.shape


@pytest.mark.parametrize("cutoff", [0.0, -1.0, float("nan")])
def test_a_bad_cutoff_is_refused(cutoff):
    with pytest.raises(ExoPinError, match="--lowpass: expected a positive cut-off"):
        lowpass(np.arange(10.0), np.zeros(10), cutoff)


def test_a_cutoff_beyond_nyquist_becomes_049_of_the_rate_as_opensims():
    t, y = _signal()
    np.testing.assert_array_equal(lowpass(t, y, 500.0)[1], lowpass(t, y, 0.49 * 120.0)[1])
