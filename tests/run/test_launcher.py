"""The sweep launcher's preflight: which jobs it composes and checks before any worker."""

from __future__ import annotations

from tdrg.run.launcher import representatives


def jobs(methods: list[str], gammas: list[str], seeds: range) -> list[list[str]]:
    return [
        [f"seed={s}", f"method={m}", f"gamma={g}"] for s in seeds for m in methods for g in gammas
    ]


def test_every_value_of_every_key_is_in_some_representative_job() -> None:
    sweep = jobs(["td", "rg"], ["0.9", "0.99", "1.0"], range(40))
    picked = [sweep[i] for i in representatives(sweep)]
    held = {o for job in picked for o in job}
    assert {"method=td", "method=rg", "gamma=0.9", "gamma=0.99", "gamma=1.0"} <= held
    assert {"seed=0", "seed=39"} <= held  # a seed range: its ends
    assert len(picked) <= 2 + 3 + 2  # not all 240 jobs


def test_a_bad_value_only_in_the_last_job_is_in_a_representative() -> None:
    sweep = [[f"seed={s}", "gamma=0.9"] for s in range(50)]
    sweep.append(["seed=50", "gamma=1.0"])
    assert len(sweep) - 1 in representatives(sweep)


def test_one_job_is_its_own_representative() -> None:
    assert representatives([["seed=3"]]) == [0]
    assert representatives([[]]) == [0]


def _in_a_forked_child(probe) -> str:
    """probe()'s string as computed in a forked copy of this process (one thread there)."""
    import os

    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            os.write(w, probe().encode())
        finally:
            os._exit(0)
    os.close(w)
    os.waitpid(pid, 0)
    with os.fdopen(r) as f:
        return f.read()


def test_workers_are_forked_from_a_one_thread_parent_else_from_the_fork_server() -> None:
    import threading
    import time

    from tdrg.run.launcher import PRELOAD, worker_context

    def probe() -> str:
        import sys

        first = worker_context().get_start_method()
        loaded = all(m in sys.modules for m in PRELOAD)  # what each worker would import
        t = threading.Thread(target=time.sleep, args=(1.0,))
        t.start()
        second = worker_context().get_start_method()
        t.join()
        return f"{first} {loaded} {second}"

    assert _in_a_forked_child(probe) == "fork True forkserver"
