"""A confirmatory study is declared before its runs: its plan in the store, refused after the
data, run only as declared and only by the code it was declared for."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg import identity
from tdrg.report import claims, study
from tdrg.report.__main__ import main as report
from tdrg.report.query import ReportError
from tdrg.tracking import open_store, studies
from tests.test_train_cli import TINY, cli, runs_in


def paper(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tdrg.paper", *args], cwd=cwd, capture_output=True, text=True
    )


def declare(uri: str, name: str, base: int) -> int:
    args = ["--uri", uri, "--declare", name, "--scale", "paper"]
    return report([*args, "--only", "td_vs_rg_gridworld", "--seed-base", str(base)])


def test_the_plan_fixes_claims_code_seeds_and_family(tmp_path: Path, capsys) -> None:
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    assert declare(uri, "gw1", 5000) == 0
    assert "Run it: python -m tdrg.paper --study gw1" in capsys.readouterr().out
    plan = studies.load(open_store(uri), "gw1")
    assert plan["code_version"] == identity.code_version()
    assert plan["claims_sha256"] == study.claims_hash()
    assert plan["experiments"] == [
        {
            "experiment": "td_vs_rg_gridworld",
            "methods": ["td", "rg"],
            "trials": 80,
            "seeds": [5000, 5079],
        }
    ]
    mine = [c.id for c in claims.load() if c.experiment == "td_vs_rg_gridworld"]
    assert [c["id"] for c in plan["claims"]] == mine and plan["family"] == len(mine)
    assert plan["expected_false_verdicts"] == pytest.approx(0.05 * len(mine))
    assert declare(uri, "gw1", 6000) == 1  # a name is declared once
    assert "already declared" in capsys.readouterr().err


@pytest.mark.slow
def test_a_plan_after_the_data_is_refused(tmp_path: Path, capsys) -> None:
    out = cli(tmp_path, "+experiment=td_vs_rg_gridworld", "method=td", *TINY, "eval.every=0")
    assert out.returncode == 0, out.stderr[-2000:]
    uri = f"sqlite:///{tmp_path}/mlruns/mlflow.db"
    assert declare(uri, "late", 0) == 1
    assert "seed base 0 already has runs of these experiments" in capsys.readouterr().err
    with pytest.raises(ReportError, match="has no mid scale"):
        study.build_plan("x", "mid", ["td_vs_rg_gridworld"], 10)


@pytest.mark.slow
def test_a_study_runs_only_as_declared_and_only_by_its_code(tmp_path: Path) -> None:
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    assert declare(uri, "gw1", 5000) == 0
    store = f"tracking.uri={uri}"
    est = paper(tmp_path, "--study", "gw1", "--estimate", store)
    assert est.returncode == 0 and "td_vs_rg_gridworld       160" in est.stdout, est.stderr
    bad = paper(tmp_path, "--study", "gw1", store, "train.steps=5")
    assert bad.returncode == 2 and "runs its plan as declared: drop train.steps=5" in bad.stderr
    none = paper(tmp_path, "--study", "gw2", store)
    assert none.returncode == 2 and "no study 'gw2' is declared" in none.stderr
    client = MlflowClient(uri)
    plan = studies.load(client, "gw1")
    studies.write(client, {**plan, "study": "old", "code_version": "0" * 16})
    old = paper(tmp_path, "--study", "old", store)
    assert old.returncode == 2 and "was declared for code 0000000000000000" in old.stderr


@pytest.mark.slow
def test_a_studys_runs_carry_its_tag(tmp_path: Path) -> None:
    args = ["+experiment=td_vs_rg_gridworld", "method=td", "experiment.study=gw1", *TINY]
    out = cli(tmp_path, *args, "eval.every=0")
    assert out.returncode == 0, out.stderr[-2000:]
    (run,) = runs_in(tmp_path)
    assert run.data.tags["tdrg.study"] == "gw1"
