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
