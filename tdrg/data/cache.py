"""An on-disk cache of arrays keyed by what defines them: atomic writes, checked reads."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

FORMAT = 1  # bump when the stored layout changes: old entries then read as stale


def key_of(spec: dict[str, Any]) -> str:
    """A stable hash of a JSON-able description of the data."""
    blob = json.dumps({"format": FORMAT, **spec}, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def content_digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _read(path: Path, spec: dict[str, Any]) -> dict[str, np.ndarray]:
    """Load and verify an entry; raise ValueError saying why it is unusable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise ValueError(f"unreadable ({type(e).__name__}: {e})") from e
    meta_raw = arrays.pop("__meta__", None)
    if meta_raw is None:
        raise ValueError("no metadata")
    meta = json.loads(bytes(meta_raw).decode())
    if meta.get("spec") != json.loads(json.dumps({"format": FORMAT, **spec}, sort_keys=True)):
        raise ValueError("stale (built from a different definition)")
    if meta.get("digest") != content_digest(arrays):
        raise ValueError("corrupt (checksum mismatch)")
    return arrays


def _write(path: Path, spec: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Write to a temporary file beside `path`, then rename: readers never see half a file."""
    meta = {"spec": {"format": FORMAT, **spec}, "digest": content_digest(arrays)}
    payload = dict(arrays, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cached(
    cache_dir: str | Path,
    label: str,
    spec: dict[str, Any],
    build: Callable[[], dict[str, np.ndarray]],
) -> tuple[dict[str, np.ndarray], Path]:
    """Return the arrays for `spec` from the cache, building (and storing) them if needed.

    A corrupt or stale entry is reported with a warning and rebuilt; a cache folder that
    cannot be written costs one warning and the rebuild next time, never the run.
    """
    path = Path(cache_dir).expanduser() / f"{label}-{key_of(spec)}.npz"
    if path.exists():
        try:
            return _read(path, spec), path
        except ValueError as why:
            log.warning("dataset cache %s is %s; rebuilding it", path, why)
    arrays = build()
    try:
        _write(path, spec, arrays)
    except OSError as e:  # the cache saves time only: the run goes on with the arrays built
        log.warning(
            "dataset cache not written to %s (%s); going on without it (TDRG_CACHE_DIR or "
            "data.cache_dir names a writable folder)",
            path.parent,
            e.strerror or type(e).__name__,
        )
    return arrays, path
