"""lmesim.io.checkpoint: exact round trip, atomic replacement, pruning, refusals and the case hash."""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.io.case import load_case
from lmesim.io.checkpoint import (
    CheckpointError,
    CheckpointWriter,
    case_hash,
    checkpoint_paths,
    latest_checkpoint,
    read_checkpoint,
)
from tests.plate_case import PLATE_CASE

CASE = PLATE_CASE

META = {"analysis": "thermal_transient", "case": "plate", "case_hash": "x", "time_s": 0.1, "history_rows": 3,
        "frames": 1, "framed_step": 0, "wall_time_s": 0.5}


def _writer(tmp_path, keep=2):
    owned: list[str] = []
    return CheckpointWriter(tmp_path, keep, owned.append), owned


def test_round_trip_is_exact(tmp_path):
    writer, owned = _writer(tmp_path)
    rng = np.random.default_rng(1)
    state = {"T_K": rng.random(7) * 1e3, "F": rng.random((5, 3, 3)), "flags": np.arange(4, dtype=np.int32),
             "dt_s": 1.0 / 3.0, "tiny": 5e-324, "step": 12, "scheme": "newmark", "big": 2**62}
    path = writer.write({**META, "step": 12}, state)
    assert path.name == "checkpoint_00000012.npz" and owned == [path.name, path.name + ".tmp"]
    assert not (tmp_path / (path.name + ".tmp")).exists()
    ck = read_checkpoint(path)
    assert ck.step == 12 and ck.time_s == 0.1 and ck.meta["frames"] == 1
    assert set(ck.state) == set(state)
    for name, value in state.items():
        if isinstance(value, np.ndarray):
            assert ck.state[name].dtype == value.dtype and np.array_equal(ck.state[name], value)
        else:
            assert ck.state[name] == value and type(ck.state[name]) is type(value)


def test_only_the_newest_are_kept(tmp_path):
    writer, _ = _writer(tmp_path, keep=2)
    for step in (10, 20, 30):
        writer.write({**META, "step": step}, {"x": np.zeros(2)})
    assert [p.name for p in checkpoint_paths(tmp_path)] == ["checkpoint_00000020.npz", "checkpoint_00000030.npz"]
    writer, _ = _writer(tmp_path, keep=1)  # a writer removes only the checkpoints it knows of
    writer.write({**META, "step": 40}, {"x": np.zeros(2)})
    assert len(checkpoint_paths(tmp_path)) == 3


@pytest.mark.parametrize("state", [{"a/b": 1.0}, {"__meta__": 1.0}, {"": 1.0}, {"flag": True},
                                   {"o": np.array([object()])}, {"l": [1.0, 2.0]}],
                         ids=["slash", "dunder", "empty", "bool", "object_array", "list"])
def test_bad_state_is_a_programming_error(tmp_path, state):
    writer, _ = _writer(tmp_path)
    with pytest.raises(ValueError):
        writer.write({**META, "step": 1}, state)
    assert checkpoint_paths(tmp_path) == []


def test_metadata_missing_a_key_is_corrupt(tmp_path):
    writer, _ = _writer(tmp_path)
    meta = {k: v for k, v in META.items() if k != "history_rows"}
    path = writer.write({**meta, "step": 3}, {})
    with pytest.raises(CheckpointError, match="history_rows"):
        read_checkpoint(path)


def _case(tmp_path, text=CASE, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_case(path)


def test_case_hash_follows_the_results_not_the_text(tmp_path):
    base = case_hash(_case(tmp_path))
    # layout, comments, an explicit default, the checkpoint interval, plots: same results
    assert case_hash(_case(tmp_path, "# note\n" + CASE.replace("dt_s = 10.0", "dt_s = 10.0  # s"))) == base
    assert case_hash(_case(tmp_path, CASE + "\n[initial]\ntemperature_K = 293.15\n")) == base
    assert case_hash(_case(tmp_path, CASE + "\n[checkpoint]\nevery_steps = 3\n")) == base
    assert case_hash(_case(tmp_path, CASE + "\n[output]\nplots = false\n")) == base
    # anything that changes the results changes the hash
    assert case_hash(_case(tmp_path, CASE.replace("46.0", "46.5"))) != base
    assert case_hash(_case(tmp_path, CASE.replace("793.15", "793.25"))) != base
    assert case_hash(_case(tmp_path, CASE + "\n[output]\nfield_every = 2\n")) != base
    assert case_hash(_case(tmp_path, CASE.replace('name = "plate"', 'name = "other"'))) != base


MESH = """$MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
4
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
$EndNodes
$Elements
2
1 2 2 0 1 1 2 3
2 2 2 0 1 1 3 4
$EndElements
"""


def test_case_hash_covers_the_mesh_file_content(tmp_path):
    text = CASE.replace('shape = "rectangle"\norigin_m = [0.0, 0.0]\nsize_m = [0.3, 0.1]\ndivisions = [6, 2]',
                        'shape = "mesh"\nfile = "square.msh"')
    (tmp_path / "square.msh").write_text(MESH)
    base = case_hash(_case(tmp_path, text))
    (tmp_path / "square.msh").write_text(MESH.replace("3 1 1 0", "3 1 1.5 0"))
    assert case_hash(_case(tmp_path, text)) != base
    moved = tmp_path / "moved"  # the same content elsewhere restarts
    moved.mkdir()
    (moved / "square.msh").write_text(MESH)
    assert case_hash(_case(moved, text)) == base


def test_latest_refuses_another_analysis(tmp_path):
    case = _case(tmp_path)
    writer, _ = _writer(tmp_path)
    writer.write({**META, "analysis": "thermomechanical", "case_hash": case_hash(case), "step": 4}, {})
    with pytest.raises(CheckpointError, match="thermomechanical analysis"):
        latest_checkpoint(tmp_path, case, "thermal_transient")
    assert latest_checkpoint(tmp_path, case, "thermomechanical").step == 4
