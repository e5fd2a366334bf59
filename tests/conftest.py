"""Shared fixtures: models are built in the test (no downloads), seeded generators."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # One thread per xdist worker (and in the commands the tests start): two workers each running
    # torch or numba on every core oversubscribe a 2-core machine many times over. The studies'
    # runs stay in the worker too (exo_pin.studies.parallel): xdist already uses every core.
    for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS", "EXO_PIN_WORKERS"):
        os.environ[_var] = "1"

import numpy as np
import pytest

import exo_pin
from exo_pin import Subject


@pytest.fixture(scope="session")
def subject() -> Subject:
    return exo_pin.DEFAULT_SUBJECT


@pytest.fixture(scope="session")
def robot(subject):
    """The default subject's leg: paper coefficients, default armature, leg friction."""
    return exo_pin.load_subject(subject)


@pytest.fixture(scope="session")
def bare_robot(subject):
    """The same leg with zero armature (the paper's model) and no friction."""
    return exo_pin.load_subject(subject, armature=0.0, friction=None, geometry=False)


@pytest.fixture(scope="session")
def panda():
    return exo_pin.load_example_robot("panda", geometry=False)


@pytest.fixture(scope="session")
def controller_options():
    """``make_controller``'s options by controller: the hybrid needs its network (the default shipped one)."""
    from exo_pin.networks import resolve

    net = resolve()
    return lambda name: {"net": net} if name == "hybrid" else {}


@pytest.fixture()
def net():
    """An untrained paper MLP (seeded) with min-max scalers set: joint j's torque range is [-j, 2j] N m."""
    import torch

    from exo_pin.networks.mlp import InverseDynamicsNet

    torch.manual_seed(0)
    n = InverseDynamicsNet()
    rng = np.random.default_rng(1)
    x = rng.normal(size=(100, 23)) * np.linspace(0.1, 50, 23)
    n.set_scalers(x.min(0), x.max(0), -np.arange(1, 8), np.arange(1, 8) * 2.0)
    return n


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_state(robot, rng, margin_deg: float = 10.0):
    """A random (q, v, a) within the joint limits, kept ``margin_deg`` off the hip gimbal."""
    while True:
        q = robot.random_configuration(rng)
        if not robot.is_exo_leg or exo_pin.leg.model.hip_singularity_margin(q) > np.radians(margin_deg):
            break
    return q, rng.normal(0.0, 2.0, robot.nv), rng.normal(0.0, 10.0, robot.nv)


def tree_sha256(path) -> dict:
    """Every file under ``path`` (or ``path`` itself, a file) as relative path -> SHA-256 of its bytes."""
    import hashlib
    from pathlib import Path

    path = Path(path)
    if path.is_file():
        return {".": hashlib.sha256(path.read_bytes()).hexdigest()}
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture()
def snapshot():
    """``snapshot(path)``: a tree's bytes (relative path -> SHA-256), to show that a refusal changed nothing."""
    return tree_sha256


if os.environ.get("EXO_PIN_TOL_AUDIT"):  # the tolerance audit of issue 33 (tests/_tolerance_audit.py); off by default
    from tests import _tolerance_audit

    _tolerance_audit.install()

    def pytest_collection_modifyitems(items):
        for mod in {item.module for item in items if getattr(item, "module", None) is not None}:
            _tolerance_audit.wrap_module(mod)

    def pytest_sessionfinish(session):
        _tolerance_audit.dump(os.environ["EXO_PIN_TOL_AUDIT"])
