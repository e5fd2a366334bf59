"""Motion families in one store, scalers of each kind, the NMSE normaliser, resumable training, new options."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import exo_pin
from exo_pin.cli import main
from exo_pin.dataset import GenerationConfig, generate, make_plan, open_dataset
from exo_pin.dataset.evalsets import evalset_configs, read_index
from exo_pin.dataset.plan import FAMILIES, STATE_QD_SD, random_states
from exo_pin.errors import ExoPinError
from exo_pin.motion.walking import normative_motion
from exo_pin.networks.checkpoint import resolve, save
from exo_pin.networks.mlp import InverseDynamicsNet, folded_layers
from exo_pin.sim.stack import RobotStack, ideal_torques_batch
from exo_pin.util.resources import rom_limits

MIXED = dict(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(60.0, 70.0), weights_lb=(160.0, 220.0),
             normative_motions=2, normative_duration_s=1.5, gait_motions=1, gait_duration_s=1.0, states=6000,
             states_block=1000, states_subjects=2, walking=("fast",), walking_duration_s=1.0, downsample=5)


@pytest.fixture(scope="module")
def mixed_store(tmp_path_factory):
    path = tmp_path_factory.mktemp("fam") / "mixed.zarr"
    generate(GenerationConfig(**MIXED), path, workers=2, progress=False)
    return path


def test_paper_grid_keeps_its_configuration_hash():
    """Fields added for the new families stay out of an old configuration: the shipped paper-grid
    model's data set still has the same name (and its stores stay resumable)."""
    meta = json.loads((exo_pin.networks.checkpoint.PRETRAINED_DIR / "paper-grid" / "model.json").read_text())
    assert GenerationConfig.paper().hash() == meta["trained_on"]["config_sha256"]
    assert GenerationConfig.paper(states=10).hash() != GenerationConfig.paper().hash()


def test_every_family_in_one_store(mixed_store):
    ds = open_dataset(mixed_store)
    cfg = GenerationConfig(**MIXED)
    fams = ds.families()
    assert list(fams) == ["paper", "random", "normative", "walking", "states"]
    assert fams["states"] == 6000
    assert sum(fams.values()) == len(ds) == make_plan(cfg).n_rows
    # select() partitions the rows.
    parts = [ds.select(f).rows for f in fams]
    np.testing.assert_array_equal(np.sort(np.concatenate(parts)), ds.rows)
    # The normative rows are the family's motions, recorded at every 5th sample.
    x, _, run = ds.select("normative").arrays()
    first = run == run.min()
    np.testing.assert_allclose(x[first, :7], normative_motion(0, 1.5, 1000.0).q[::5], atol=1e-6)
    with pytest.raises(ExoPinError, match="unknown wrong"):
        ds.select("wrong")


def test_states_are_labelled_with_ideal_dynamics_of_their_own_subjects(mixed_store):
    ds = open_dataset(mixed_store)
    cfg = GenerationConfig(**MIXED)
    x, y, run = ds.select("states").arrays()
    lo, hi = rom_limits()
    assert np.all(x[:, :7] >= lo - 1e-6) and np.all(x[:, :7] <= hi + 1e-6)
    assert 0.8 * STATE_QD_SD < x[:, 7:14].std() < 1.2 * STATE_QD_SD
    # Subjects: drawn over the grid's envelope, each block its own.
    subjects = {tuple(r) for r in np.round(x[:, 21:], 4)}
    assert len(subjects) == 6000 // 1000
    assert x[:, 21].min() >= exo_pin.Subject.from_imperial(60, 160).height_m - 1e-6
    assert x[:, 22].max() <= exo_pin.Subject.from_imperial(70, 220).mass_kg + 1e-4
    # The labels: rnea + friction of that subject at that state (first block, first subject).
    block = [m for m in cfg.motions() if m.family == "states"][0]
    h, w = block.subjects[0]
    leg = exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False)
    states = random_states(block.seed, block.rows)
    expected = ideal_torques_batch(RobotStack([leg]), states)[:, 0]
    first = run == run.min()
    np.testing.assert_allclose(x[first, :21], np.hstack([states.q, states.qd, states.qdd]), rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(y[first], expected, rtol=1e-5, atol=1e-3)


def test_family_stride_samples_each_family(mixed_store):
    from exo_pin.dataset.plan import FAMILIES

    ds = open_dataset(mixed_store)
    every = np.ones(len(FAMILIES), int)
    every[FAMILIES.index("states")] = 3
    kept = np.concatenate([f for _, _, f in ds.blocks(family_stride=every, with_family=True)])
    counts = np.bincount(kept, minlength=len(FAMILIES))
    fams = ds.families()
    assert counts[FAMILIES.index("paper")] == fams["paper"]
    states = ds.select("states").rows
    assert counts[FAMILIES.index("states")] == int((states % 3 == 0).sum()) < fams["states"] / 2


def test_moments_match_numpy(mixed_store):
    ds = open_dataset(mixed_store)
    x, y, _ = ds.arrays()
    mx, sx, my, sy = ds.moments()
    np.testing.assert_allclose(mx, x.astype(np.float64).mean(0), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sx, x.astype(np.float64).std(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(sy, y.astype(np.float64).std(0), rtol=1e-5)


@pytest.mark.parametrize("kind", ["standard", "minmax"])
def test_scalers_round_trip(kind, tmp_path):
    rng = np.random.default_rng(1)
    x = rng.normal(3.0, 5.0, size=(400, 23))
    x[:, 22] = 70.0  # a constant column maps to 0, never to inf
    y = rng.normal(-2.0, 40.0, size=(400, 7))
    net = InverseDynamicsNet((9, 5), scaler=kind)
    stats = {"x_min": x.min(0), "x_max": x.max(0), "y_min": y.min(0), "y_max": y.max(0),
             "x_mean": x.mean(0), "x_sd": x.std(0), "y_mean": y.mean(0), "y_sd": y.std(0)}
    net.fit_scalers(stats)
    xt, yt = torch.as_tensor(x), torch.as_tensor(y)
    xn, yn = net.normalize_inputs(xt, torch.float64), net.normalize_outputs(yt, torch.float64)
    if kind == "standard":
        np.testing.assert_allclose(xn[:, :22].mean(0), 0, atol=1e-12)
        np.testing.assert_allclose(xn[:, :22].std(0, unbiased=False), 1, atol=1e-12)
    else:
        np.testing.assert_allclose(xn[:, :22].min(0).values, -1, atol=1e-12)
        np.testing.assert_allclose(xn[:, :22].max(0).values, 1, atol=1e-12)
    assert torch.all(xn[:, 22] == 0)
    np.testing.assert_allclose(net.denormalize_outputs(yn).numpy(), y, atol=1e-10)
    # Saved and loaded: the same kind and the same numbers; the folded single-sample path agrees.
    save(net, tmp_path / "m")
    back = resolve(tmp_path / "m")
    meta = back.metadata
    assert back.scaler == kind and meta["architecture"]["scaler"] == kind
    np.testing.assert_array_equal(back.predict(x[:5]), net.predict(x[:5]))
    W, b = folded_layers(back)
    h = x[0]
    for i, (Wi, bi) in enumerate(zip(W, b)):
        h = Wi @ h + bi
        h = np.tanh(h) if i < len(W) - 1 else h
    np.testing.assert_allclose(h, net.predict(x[0]), rtol=1e-5, atol=1e-5)  # torch runs the layers in float32


def test_nmse_divides_by_the_reference_variance(mixed_store, tmp_path):
    from exo_pin.training.metrics import evaluate
    from exo_pin.training.run import nmse_normaliser

    ds = open_dataset(mixed_store)
    norm = nmse_normaliser(ds)
    assert norm["what"] == "paper grid, test split"
    _, y = ds.select("paper").load("test")
    np.testing.assert_allclose(norm["torque_variance"], y.var(0), rtol=1e-5)
    net = InverseDynamicsNet((4,), scaler="standard")
    net.fit_scalers({"x_mean": np.zeros(23), "x_sd": np.ones(23), "y_mean": np.zeros(7), "y_sd": np.ones(7)})
    x, y = ds.select("walking").load()
    mse = ((net.predict(x) - y) ** 2).mean(0)
    by_ref = evaluate(net, x, y, norm["torque_variance"])
    np.testing.assert_allclose(list(by_ref["nmse"].values()), mse / np.asarray(norm["torque_variance"]), rtol=1e-5)
    # Walking has no ankle inversion: by its own variance joint 7 would be undefined, by the reference it is not.
    assert np.isfinite(list(by_ref["nmse"].values())).all()


class _Stop(Exception):
    pass


@pytest.mark.parametrize("optimizer", ["adam", "lm"])
def test_training_resumes_where_it_stopped(mixed_store, tmp_path, monkeypatch, optimizer):
    """Killed after its first epoch, the same call continues and ends with the same weights."""
    from exo_pin.training import optimizers as train_mod
    from exo_pin.training.run import TrainOptions, run_training

    opts = TrainOptions(optimizer=optimizer, epochs=3, batch_size=512, lm_samples=300, hidden=(6,), progress=False,
                        family_weights=(("states", 0.5),))
    whole = run_training(mixed_store, tmp_path / "whole", opts)
    saves = {"n": 0}
    real = train_mod._save_state

    def save_then_die(path, state):
        real(path, state)
        saves["n"] += 1
        if saves["n"] == 1:
            raise _Stop

    monkeypatch.setattr(train_mod, "_save_state", save_then_die)
    with pytest.raises(_Stop):
        run_training(mixed_store, tmp_path / "cut", opts)
    resumed = run_training(mixed_store, tmp_path / "cut", opts)
    a, b = resolve(tmp_path / "whole"), resolve(tmp_path / "cut")
    for pa, pb in zip(a.parameters(), b.parameters()):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0)
    assert len(resumed["history"]["val"]) == len(whole["history"]["val"])


def test_evalset_configs_hold_out_subjects_and_seeds():
    sets = evalset_configs()
    assert set(sets) == {"paper", "normative", "random", "walking_slow", "walking_fast", "cgm23_spont"}
    train = GenerationConfig.paper(normative_motions=3, gait_motions=3)
    grid = set(train.subjects())
    for cfg in sets.values():
        assert not grid & set(cfg.subjects())
    assert {m.seed for m in sets["normative"].motions()}.isdisjoint({m.seed for m in train.motions() if m.mode == "normative"})
    assert [m.walking for m in sets["walking_fast"].motions()] == ["fast"]
    assert [m.walking for m in sets["cgm23_spont"].motions()] == ["cgm23_spont"]  # and never in a training store
    assert all(m.walking != "cgm23_spont" for m in train.motions())


def test_read_index_refuses_a_folder_that_is_not_one(tmp_path):
    (tmp_path / "sets.json").write_text("[]")
    with pytest.raises(ExoPinError, match="not an `exo-pin evalsets` index"):
        read_index(tmp_path)


def _run(capsys, *args):
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("args", "needle"), [
    (["generate", "--gait", "normative"], "--gait: expected normative:N or random:N"),
    (["generate", "--gait", "brisk:3"], "--gait: expected normative:N or random:N"),
    (["generate", "--gait", "normative:-1"], "--gait"),
    (["generate", "--states", "-5"], "--states"),
    (["generate", "--subjects", "65"], "--subjects: expected HEIGHT_IN:WEIGHT_LB"),
    (["generate", "--subjects", "65:-3"], "--subjects"),
    (["generate", "--subjects", "10:150"], "height"),
    (["generate", "--grid", "none", "--modes", "sequential"], "--grid none: takes no --modes"),
    (["generate", "--grid", "tiny"], "--grid"),
    (["train", "--data", "x.zarr", "--hidden", "0"], "--hidden"),
    (["train", "--data", "x.zarr", "--hidden", ","], "--hidden"),
    (["train", "--data", "x.zarr", "--family-weight", "gym=2"], "--family-weight: expected FAMILY=WEIGHT"),
    (["train", "--data", "x.zarr", "--family-weight", "states=-1"], "--family-weight"),
    (["train", "--data", "x.zarr", "--scaler", "robust"], "--scaler"),
    (["train", "--data", "x.zarr", "--family-stride", "states=0"], "--family-stride"),
    (["train", "--data", "x.zarr", "--family-stride", "gym=2"], "--family-stride: expected FAMILY=N"),
    (["train", "--data", "x.zarr", "--model", "huge"], "--model"),
    (["track", "--controller", "hybrid", "--trajectory", "walking:slow:0.1", "--network", "no/such/dir"],
     "neither a shipped network"),
    (["track", "--controller", "pd", "--trajectory", "walking:brisk"], "--trajectory: expected walking"),
    (["compare", "--modes", "walking,running"], "--modes: unknown running"),
    (["compare", "--network", "no/such/dir"], "neither a shipped network"),
    (["anova", "--network", "no/such/dir"], "neither a shipped network"),
    (["demo", "--network", "huge"], "neither a shipped network"),
    (["evaluate", "--network", "huge", "--test", "x.zarr"], "neither a shipped network"),
])
def test_new_options_refuse_bad_values(capsys, tmp_path, args, needle):
    code, err = _run(capsys, *args, "--output", tmp_path / ("o.json" if args[0] == "evaluate" else "o"))
    lines = [ln for ln in err.strip().splitlines() if "error" in ln]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err and needle in err, err


def test_lm_refuses_a_wide_network(mixed_store, tmp_path):
    from exo_pin.training.run import TrainOptions, run_training

    with pytest.raises(ExoPinError, match="use --optimizer adam"):
        run_training(mixed_store, tmp_path / "w", TrainOptions(model="wide", optimizer="lm", progress=False))


def test_train_with_an_evalsets_folder(mixed_store, tmp_path, capsys):
    """`--eval DIR` scores every set of the index, by the reference variance."""
    (tmp_path / "ev").mkdir()
    (tmp_path / "ev" / "sets.json").write_text(json.dumps({"sets": {"mixed": str(mixed_store)}}))
    code, _ = _run(capsys, "train", "--data", mixed_store, "--model", "wide", "--hidden", "8", "--epochs", "1",
                   "--eval", tmp_path / "ev", "--output", tmp_path / "m", "--no-progress")
    assert code == 0
    meta = json.loads((tmp_path / "m" / "model.json").read_text())
    assert set(meta["metrics"]) == {"test", "mixed"} and meta["metrics"]["mixed"]["nmse_by"] == "reference variance"
    assert meta["options"]["optimizer"] == "adam" and meta["architecture"]["hidden"] == [8]
    assert set(meta["trained_on"]["families"]) == set(FAMILIES)


def test_wide_hybrid_tick_is_the_network_plus_pd(robot):
    """The fused single-sample path serves any width: the wide MLP's tick equals torch + PD."""
    from exo_pin.controllers import Reference
    from exo_pin.controllers.pd import Hybrid
    from exo_pin.features import LEG, subject_row

    torch.manual_seed(3)
    net = InverseDynamicsNet((128, 128), scaler="standard")
    rng = np.random.default_rng(2)
    net.set_standard_scalers(rng.normal(size=23), rng.uniform(0.5, 2, 23), rng.normal(size=7), rng.uniform(5, 50, 7))
    hybrid = Hybrid(robot, net=net)
    q, v = rng.normal(size=7) * 0.3, rng.normal(size=7)
    ref = Reference(q + 0.01, v - 0.02, rng.normal(size=7))
    tau = hybrid.compute(0.0, q, v, ref)
    h, m = subject_row(robot.subject)
    ff = net.predict(LEG.pack(ref.q, ref.qd, ref.qdd, h, m))
    np.testing.assert_allclose(tau, ff + hybrid.kp * (ref.q - q) + hybrid.kv * (ref.qd - v), rtol=1e-5, atol=1e-4)


def test_states_speed_cap_truncates_qd_and_keeps_the_rest():
    """--states-max-speed: every joint speed within the cap, q and qdd drawn as without it, the
    uncapped stream unchanged, the configuration's hash unchanged at the default."""
    import math

    from exo_pin.dataset.plan import GenerationConfig, random_states

    free, capped = random_states(3, 4000), random_states(3, 4000, max_speed_deg_s=100.0)
    assert np.abs(free.qd).max() > math.radians(100.0)
    assert np.abs(capped.qd).max() <= math.radians(100.0)
    np.testing.assert_array_equal(capped.q, free.q)
    np.testing.assert_array_equal(capped.qdd, free.qdd)
    inside = np.abs(free.qd) <= math.radians(100.0)
    np.testing.assert_array_equal(capped.qd[inside], free.qd[inside])
    base = GenerationConfig(states=100)
    assert "states_max_speed_deg_s" not in base.to_dict()
    assert GenerationConfig(states=100, states_max_speed_deg_s=100.0).hash() != base.hash()
    with pytest.raises(ValueError, match="states_max_speed"):
        GenerationConfig(states=100, states_max_speed_deg_s=-1.0)
