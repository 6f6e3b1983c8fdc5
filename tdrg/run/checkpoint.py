"""Checkpoints of a job's training group: written atomically, read with weights_only=True.

A checkpoint holds everything the next step depends on (the learner's networks, optimiser,
schedule and, online, replay buffer, RNG streams and env episode; the loop's divergence
guards; the evaluators' accumulated tables) so a resumed run ends bitwise where an
uninterrupted one would. A run is found again by its key: a hash of its resolved config,
its place in a stack and the code's commit.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import torch

from tdrg.run.failures import CheckpointError

VOLATILE = ("tracking.", "checkpoint.", "train.progress", "resume")
"""Config keys that do not change a run's numbers (where it is logged, how it is resumed)."""


MIN_FREE = 1 << 20
"""Below this many free bytes a failed write is taken as a full disk."""


def run_key(flat: dict[str, str], commit: str, place: str = "1/1") -> str:
    """The deterministic key of a run: its numbers-defining config, stack place and commit."""
    kept = {k: v for k, v in flat.items() if not k.startswith(VOLATILE)}
    blob = json.dumps({"config": kept, "commit": commit, "place": place}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def group_path(directory: str | Path, keys: list[str]) -> Path:
    """Where the checkpoint of the group of runs with these keys lives."""
    name = keys[0] if len(keys) == 1 else hashlib.sha256("|".join(keys).encode()).hexdigest()[:20]
    return Path(directory).expanduser() / f"{name}.pt"


def save(path: Path, state: dict[str, Any]) -> None:
    """Write `state` to `path` atomically: a kill leaves the old checkpoint or the new one.
    A write that fails (a full disk) raises CheckpointError with its cause, the old file kept."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except (OSError, RuntimeError) as e:  # torch's writer says "enforce fail at ...", not why
        raise CheckpointError(f"checkpoint {path} not written: {_why_not(path, e)}") from e
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def _why_not(path: Path, e: BaseException) -> str:
    if isinstance(e, OSError) and e.strerror:
        return e.strerror
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return str(e).strip().splitlines()[0]
    if free < MIN_FREE:
        return f"No space left on device ({free // 1024} KiB free in {path.parent})"
    return str(e).strip().splitlines()[0]


def load(path: Path) -> dict[str, Any] | None:
    """The checkpoint at `path` (None if there is none); tensors and plain data only."""
    if not path.exists():
        return None
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated by a crash of the disk, or not ours
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise CheckpointError(
            f"checkpoint {path} is unreadable ({first}); delete it to start over"
        ) from e


def remove(path: Path) -> None:
    path.unlink(missing_ok=True)
