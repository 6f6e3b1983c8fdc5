"""Checkpoints of a job's training group: written atomically, read with weights_only=True.

A checkpoint holds everything the next step depends on (the learner's networks, optimiser,
schedule and, online, replay buffer, RNG streams and env episode; the loop's divergence
guards; the evaluators' accumulated tables) so a resumed run ends bitwise where an
uninterrupted one would. A checkpoint records the run keys it was written for
(tdrg/identity.py) and is loaded only by those runs.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from pathlib import Path
from typing import Any

import torch

from tdrg.run.failures import CheckpointError

MIN_FREE = 1 << 20
"""Below this many free bytes a failed write is taken as a full disk."""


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


FORMAT = 2
"""Format 2 records the run keys a checkpoint was written for (format 1 did not)."""


def load_for(path: Path, keys: list[str]) -> dict[str, Any] | None:
    """The checkpoint at `path` if it was written for exactly the runs `keys` (None if there is
    none); a checkpoint of any other run, or one that does not say whose it is, is refused in
    one line and left in place, so the runs it would have resumed stay resumable."""
    state = load(path)
    if state is None:
        return None
    mine = state.get("keys") if isinstance(state, dict) else None
    if mine != list(keys):
        whose = "does not say which run it belongs to" if mine is None else "belongs to another run"
        raise CheckpointError(
            f"checkpoint {path} {whose} (key {', '.join(mine or ['?'])[:60]}, this run's "
            f"{', '.join(keys)[:60]}): delete it to train this run from its start, or rerun "
            "with resume=false"
        )
    return state


def remove(path: Path) -> None:
    path.unlink(missing_ok=True)
