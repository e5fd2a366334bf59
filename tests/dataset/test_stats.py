"""The input-output correlation analysis (exo_pin.dataset.stats): moments accumulated run by run give
numpy's Pearson r, a constant column has none, and the table."""

from __future__ import annotations

import numpy as np

from exo_pin.dataset import correlation_table, open_dataset
from exo_pin.dataset.stats import correlation_from_moments, run_moments
from exo_pin.features import Layout


def test_correlation_table_matches_numpy(small_store):
    path, _ = small_store
    ds = open_dataset(path)
    x, y, _ = ds.arrays()
    corr = np.asarray(ds.attrs["correlation"])
    expected = np.corrcoef(np.hstack([x, y]).astype(np.float64).T)[:23, 23:]
    np.testing.assert_allclose(corr, np.nan_to_num(expected), atol=1e-6)
    table = correlation_table(corr)
    assert len(table.strip().splitlines()) == 25 and "| q1_d |" in table and "tau7" in table


def test_correlation_of_a_constant_column_is_undefined():
    """One subject: height and mass do not vary, so they have no r (not 1.8e308, not 0)."""
    rng = np.random.default_rng(0)
    ref, tau = rng.normal(size=(500, 21)), rng.normal(size=(500, 1, 7))
    tau[:, 0, 0] += 2 * ref[:, 0]
    m = run_moments(ref, np.array([[1.778, 77.1]]), tau).sum(axis=0)
    r = correlation_from_moments(m)
    assert np.isnan(r[21:]).all() and np.isfinite(r[:21]).all()
    expected = np.corrcoef(np.hstack([ref, tau[:, 0]]).T)[:21, 21:]
    np.testing.assert_allclose(r[:21], expected, atol=1e-10)
    assert "| height_m | n/a |" in correlation_table(r)


def test_run_moments_are_each_runs_gram_matrix_of_1_inputs_torques(rng):
    """Z'Z of z = [1, reference, subject, torques] per run, against numpy on the rows written out (two joints)."""
    layout = Layout(2)
    ref = rng.normal(size=(40, 6)).astype(np.float32)
    subjects = np.array([[1.6, 60.0], [1.9, 100.0], [1.7, 80.0]], dtype=np.float32)
    tau = rng.normal(size=(40, 3, 2)).astype(np.float32)
    m = run_moments(ref, subjects, tau, layout)
    assert m.shape == (3, 11, 11) and m.dtype == np.float64
    for k in range(3):
        Z = np.column_stack([np.ones(40), ref, np.tile(subjects[k], (40, 1)), tau[:, k]]).astype(np.float64)
        np.testing.assert_allclose(m[k], Z.T @ Z, rtol=1e-12, atol=1e-9)
    # summed over the runs they give the Pearson r of the stacked rows
    rows = np.vstack([np.column_stack([ref, np.tile(subjects[k], (40, 1)), tau[:, k]]) for k in range(3)]).astype(np.float64)
    r = correlation_from_moments(m.sum(axis=0), layout)
    assert r.shape == (8, 2)
    np.testing.assert_allclose(r, np.corrcoef(rows.T)[:8, 8:], atol=1e-10)
    table = correlation_table(r, layout)
    assert table.splitlines()[0] == "| input | tau1 | tau2 |" and len(table.splitlines()) == 2 + 8
    assert table.splitlines()[2].startswith("| q1_d | ") and table.splitlines()[-1].startswith("| mass_kg | ")
