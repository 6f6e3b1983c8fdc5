"""The lease of a run key, on real stores (SQLite, PostgreSQL): one holder per key and
experiment."""

from __future__ import annotations

import threading
import time
import uuid

import pytest
from mlflow.tracking import MlflowClient

from tdrg.tracking import lease, open_store


def _store(uri: str) -> MlflowClient:
    open_store(uri)
    return MlflowClient(uri)


def _never_a_run() -> None:
    return None


def _named(client: MlflowClient, name: str) -> str:
    """An experiment of its own (the PostgreSQL database is the session's)."""
    return client.create_experiment(f"{name}-{uuid.uuid4().hex[:8]}")


def test_the_same_key_in_another_experiment_is_another_lease(store_uri: str) -> None:
    """A run key names a run within its experiment: claiming it in experiment B while A's
    epochs are taken neither waits for A's holders nor steps past their epochs."""
    client = _store(store_uri)
    a, b = _named(client, "a"), _named(client, "b")
    for want in (0, 1):  # A's epochs 0 and 1 held, no run tagged with them yet
        assert lease.claim(client, a, "k", _never_a_run, "td-s0", watch_seconds=0.5) == want
    t0 = time.monotonic()
    assert lease.claim(client, b, "k", _never_a_run, "td-s0", watch_seconds=30.0) == 0
    assert time.monotonic() - t0 < 5.0  # taken at once, no 30 s watch of A's holders


def test_an_epoch_claimed_but_never_followed_by_its_run_is_passed_after_the_watch(
    store_uri: str,
) -> None:
    client = _store(store_uri)
    a = _named(client, "a")
    assert lease.claim(client, a, "k", _never_a_run, "td-s0", watch_seconds=0.5) == 0
    t0 = time.monotonic()
    assert lease.claim(client, a, "k", _never_a_run, "td-s0", watch_seconds=1.0) == 1
    assert time.monotonic() - t0 >= 1.0  # it watched for the holder's run first


def test_one_epoch_taken_by_many_at_once_has_one_holder(store_uri: str) -> None:
    """Eight clients take one epoch at the same instant (a barrier): exactly one gets it, on
    SQLite and on PostgreSQL alike (the experiments' unique name is the arbiter)."""
    _store(store_uri)
    a = _named(MlflowClient(store_uri), "a")
    start, got = threading.Barrier(8), []

    def take() -> None:
        client = MlflowClient(store_uri)
        start.wait()
        got.append(lease._take(client, a, "k", 0))

    threads = [threading.Thread(target=take) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert sorted(got) == [False] * 7 + [True]


@pytest.mark.parametrize("epoch", [0, 7])
def test_the_lease_name_holds_experiment_key_and_epoch(epoch: int) -> None:
    assert lease.lease_name("3", "abc", epoch) == f"tdrg-lease:3:abc:{epoch}"
