"""The dataset cache: hits, atomic writes, corrupt and stale entries rebuilt with a warning."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from tdrg.data import cache


def builder(calls: list[int]):
    def build() -> dict[str, np.ndarray]:
        calls.append(1)
        return {"x": np.arange(6.0).reshape(3, 2), "a": np.array([1, 2, 3])}

    return build


def test_second_read_is_a_hit(tmp_path: Path) -> None:
    calls: list[int] = []
    a, path = cache.cached(tmp_path, "toy", {"n": 3}, builder(calls))
    b, path2 = cache.cached(tmp_path, "toy", {"n": 3}, builder(calls))
    assert calls == [1] and path == path2 and path.exists()
    np.testing.assert_array_equal(a["x"], b["x"])
    assert list(tmp_path.iterdir()) == [path]  # no temporary files left behind


def test_an_unwritable_cache_folder_costs_a_warning_not_the_data(tmp_path: Path, caplog) -> None:
    """The cache only saves time: under a file (no folder can be made there) the arrays come
    back built, with one warning that names the variable to set."""
    (tmp_path / "file").write_text("x")
    calls: list[int] = []
    with caplog.at_level(logging.WARNING):
        arrays, _ = cache.cached(tmp_path / "file" / "cache", "toy", {"n": 3}, builder(calls))
    np.testing.assert_array_equal(arrays["a"], [1, 2, 3])
    assert calls == [1]
    (warning,) = [r.getMessage() for r in caplog.records]
    assert "going on without it" in warning and "TDRG_CACHE_DIR" in warning


def test_key_depends_on_the_definition(tmp_path: Path) -> None:
    _, p1 = cache.cached(tmp_path, "toy", {"n": 3}, builder([]))
    _, p2 = cache.cached(tmp_path, "toy", {"n": 4}, builder([]))
    assert p1 != p2


def test_corrupt_entry_is_rebuilt_with_a_warning(tmp_path: Path, caplog) -> None:
    calls: list[int] = []
    _, path = cache.cached(tmp_path, "toy", {"n": 3}, builder(calls))
    path.write_bytes(path.read_bytes()[:100])  # truncated, as by a crash mid-copy
    with caplog.at_level(logging.WARNING):
        arrays, _ = cache.cached(tmp_path, "toy", {"n": 3}, builder(calls))
    assert calls == [1, 1]
    assert "rebuilding" in caplog.text and "unreadable" in caplog.text
    np.testing.assert_array_equal(arrays["a"], [1, 2, 3])
    cache.cached(tmp_path, "toy", {"n": 3}, builder(calls))
    assert calls == [1, 1]  # the rebuilt entry is good


def test_tampered_and_stale_entries_are_detected(tmp_path: Path, caplog) -> None:
    _, path = cache.cached(tmp_path, "toy", {"n": 3}, builder([]))
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["x"] = arrays["x"] + 1  # same metadata, different numbers
    np.savez(path, **arrays)
    with caplog.at_level(logging.WARNING):
        cache.cached(tmp_path, "toy", {"n": 3}, builder([]))
    assert "checksum" in caplog.text

    other = tmp_path / "other"
    _, stale = cache.cached(other, "toy", {"n": 5}, builder([]))
    stale.rename(path)  # an entry built from another definition under this key
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        cache.cached(tmp_path, "toy", {"n": 3}, builder([]))
    assert "stale" in caplog.text


def test_failed_build_leaves_nothing(tmp_path: Path) -> None:
    def boom() -> dict[str, np.ndarray]:
        raise RuntimeError("no")

    with pytest.raises(RuntimeError):
        cache.cached(tmp_path, "toy", {"n": 1}, boom)
    assert list(tmp_path.iterdir()) == []
