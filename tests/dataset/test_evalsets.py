"""The held-out evaluation sets (exo_pin.dataset.evalsets): their configurations, the folder's index, and
reading it back."""

from __future__ import annotations

import json

import pytest

from exo_pin.dataset import evalsets
from exo_pin.dataset.evalsets import HELD_OUT_SUBJECTS, build_evalsets, evalset_configs, read_index
from exo_pin.errors import ExoPinError


def test_every_set_is_for_the_held_out_subjects_at_the_papers_downsample():
    configs = evalset_configs()
    assert list(configs) == ["paper", "normative", "random", "walking_slow", "walking_fast", "cgm23_spont"]
    for name, cfg in configs.items():
        assert cfg.subjects() == list(HELD_OUT_SUBJECTS) and cfg.downsample == 10 and cfg.seed == 1000, name
    assert len(configs["paper"].motions()) == 20 and configs["normative"].normative_motions == 3
    assert configs["random"].gait_motions == 3 and configs["random"].modes == ()
    assert configs["walking_slow"].walking == ("slow",) and configs["walking_fast"].walking == ("fast",)
    assert configs["cgm23_spont"].walking == ("cgm23_spont",) and configs["cgm23_spont"].modes == ()
    assert len({cfg.hash() for cfg in configs.values()}) == 6
    other = evalset_configs(subjects=((60.0, 180.0),), seed=7, motions=1, downsample=1)
    assert other["random"].subjects() == [(60.0, 180.0)] and other["random"].seed == 7
    assert other["normative"].normative_motions == 1 and other["paper"].downsample == 1


def test_build_writes_an_index_that_read_index_reads_back(tmp_path, monkeypatch):
    made = []

    def fake_generate(config, path, workers=None, progress=True):  # the stores themselves: tests/dataset/test_run.py
        made.append((config, path))
        path.mkdir()

    monkeypatch.setattr("exo_pin.dataset.run.generate", fake_generate)
    paths = build_evalsets(tmp_path / "sets", subjects=((65.0, 195.0),), seed=3, motions=2, progress=False)
    assert list(paths) == list(evalset_configs())
    assert [c for c, _ in made] == list(evalset_configs(((65.0, 195.0),), 3, 2).values())
    assert paths["paper"] == str(tmp_path / "sets" / "paper.zarr")
    index = json.loads((tmp_path / "sets" / evalsets.INDEX).read_text())
    assert index == {"format": "exo_pin evaluation sets v1", "subjects_in_lb": [[65.0, 195.0]], "seed": 3,
                     "sets": {name: f"{name}.zarr" for name in paths}}
    assert read_index(tmp_path / "sets") == paths


def test_read_index_names_the_file_it_cannot_read(tmp_path):
    with pytest.raises(ExoPinError, match=r"^--eval: .*sets.json is not an `exo-pin evalsets` index") as info:
        read_index(tmp_path)
    assert info.value.option == "--eval"
    (tmp_path / "sets.json").write_text(json.dumps({"format": "x"}))
    with pytest.raises(ExoPinError, match="is not an `exo-pin evalsets` index"):
        read_index(tmp_path)


def test_every_sets_store_is_checked_before_any_is_generated(tmp_path, monkeypatch):
    """A later set's folder that cannot be its store is refused before the first set runs, and nothing changes."""
    from exo_pin.dataset.evalsets import check_evalsets

    made = []
    monkeypatch.setattr("exo_pin.dataset.run.generate", lambda config, path, **kw: made.append(path))
    out = tmp_path / "sets"
    (out / "walking_slow.zarr").mkdir(parents=True)
    (out / "walking_slow.zarr" / "x.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(ExoPinError, match=r"walking_slow.zarr is a folder with files in it"):
        build_evalsets(out, progress=False)
    assert made == [] and sorted(p.name for p in out.rglob("*")) == ["walking_slow.zarr", "x.txt"]
    (out / "walking_slow.zarr" / "x.txt").unlink()
    check_evalsets(out, evalset_configs())  # an empty folder is fine
    file = tmp_path / "file"
    file.write_text("x", encoding="utf-8")
    with pytest.raises(ExoPinError, match="exists and is not a folder"):
        check_evalsets(file, evalset_configs())


def test_training_refuses_a_store_of_the_evaluation_only_walking(tmp_path):
    """cgm23_spont measures walking no network saw: `train` refuses a store holding it, before any work."""
    from exo_pin.dataset import GenerationConfig
    from exo_pin.dataset.run import generate
    from exo_pin.training.run import TrainOptions, run_training

    store = tmp_path / "cgm.zarr"
    generate(GenerationConfig(walking=("cgm23_spont",), modes=(), subject_pairs=((70.0, 170.0),), walking_duration_s=0.3,
                              downsample=10), store, workers=1, progress=False)
    with pytest.raises(ExoPinError, match=r"^--data: .*cgm23_spont, which is for evaluation only") as info:
        run_training(store, tmp_path / "model", TrainOptions(epochs=1, progress=False))
    assert info.value.option == "--data" and not (tmp_path / "model").exists()


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000, "[]", '{"sets": [1]}', '{"sets": {"a": 1}}'])
def test_read_index_refuses_a_hostile_index_in_one_line(tmp_path, text):
    (tmp_path / "sets.json").write_text(text)
    with pytest.raises(ExoPinError, match=r"^--eval: .*sets.json is not an `exo-pin evalsets` index \(") as info:
        read_index(tmp_path)
    assert "\n" not in str(info.value) and len(str(info.value)) < 300
