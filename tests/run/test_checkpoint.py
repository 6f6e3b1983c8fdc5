"""Checkpoint files: atomic writes, safe reads, bound to the runs they were written for."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from tdrg.data.replay import ReplayBuffer
from tdrg.evaluation.measurements import frame_load, frame_state
from tdrg.run import checkpoint
from tdrg.run.failures import CheckpointError


def test_save_replaces_atomically_and_reads_back_tensors_and_plain_data(tmp_path: Path) -> None:
    path = tmp_path / "ck" / "g.pt"
    rng = np.random.default_rng(5)
    state = {"t": torch.arange(4.0), "rng": rng.bit_generator.state, "png": b"\x89PNG", "n": None}
    checkpoint.save(path, state)
    checkpoint.save(path, {**state, "step": 7})
    back = checkpoint.load(path)
    assert back is not None and back["step"] == 7 and back["png"] == b"\x89PNG"
    assert torch.equal(back["t"], state["t"]) and back["rng"] == state["rng"]
    assert sorted(p.name for p in path.parent.iterdir()) == ["g.pt"]  # no temporary left
    assert checkpoint.load(tmp_path / "none.pt") is None


def test_a_corrupt_or_pickled_checkpoint_is_refused_with_its_path(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(RuntimeError, match=r"bad\.pt is unreadable"):
        checkpoint.load(bad)
    code = tmp_path / "code.pt"
    torch.save({"f": pd.DataFrame({"a": [1]})}, code)  # arbitrary objects need pickle: refused
    with pytest.raises(RuntimeError, match="unreadable"):
        checkpoint.load(code)


def test_frames_round_trip_with_their_dtypes() -> None:
    df = pd.DataFrame(
        {
            "step": np.array([0, 0, 5], dtype=np.int64),
            "V": np.array([0.1, -0.2, 3.0], dtype=np.float32),
            "set": np.where([True, False, True], "T", "O"),
        }
    )
    back = frame_load(frame_state(df))
    assert list(back.dtypes[:2]) == [np.int64, np.float32]
    pd.testing.assert_frame_equal(back, df)


def test_replay_buffer_state_round_trip_keeps_content_position_and_sampling() -> None:
    a = ReplayBuffer(5, 2, seed=3)
    for i in range(7):  # wraps around
        a.add(np.array([i, -i]), i % 2, float(i), np.array([i + 1, 0]), i == 6, False, i // 3)
    a.sample(4)
    b = ReplayBuffer(5, 2, seed=99)
    b.load_state_dict(a.state_dict())
    ta, tb = a.transitions(), b.transitions()
    assert (ta.states == tb.states).all() and (ta.episodes == tb.episodes).all()
    for _ in range(3):
        sa, sb = a.sample(6), b.sample(6)
        assert (sa["states"] == sb["states"]).all()
    a.add(np.zeros(2), 0, 0.0, np.zeros(2), False, False)
    b.add(np.zeros(2), 0, 0.0, np.zeros(2), False, False)
    assert (a.transitions().rewards == b.transitions().rewards).all()


def test_a_checkpoint_is_loaded_only_by_the_runs_it_was_written_for(tmp_path: Path) -> None:
    path = tmp_path / "g.pt"
    checkpoint.save(path, {"format": checkpoint.FORMAT, "keys": ["a", "b"], "step": 3})
    assert checkpoint.load_for(path, ["a", "b"])["step"] == 3
    assert checkpoint.load_for(tmp_path / "none.pt", ["a"]) is None
    with pytest.raises(
        CheckpointError, match=r"belongs to another run \(key a, b, this run's b, a\)"
    ):
        checkpoint.load_for(path, ["b", "a"])  # a stack's places are part of whose it is
    checkpoint.save(path, {"format": 1, "step": 3})  # written before checkpoints named their runs
    with pytest.raises(CheckpointError, match="does not say which run it belongs to"):
        checkpoint.load_for(path, ["a", "b"])
    assert path.exists()  # refused, not removed
