"""A confirmatory study is declared before its runs: its plan in the store, refused after the
data, run only as declared and only by the code it was declared for."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg import catalog, identity
from tdrg.report import claims, study
from tdrg.report.__main__ import main as report
from tdrg.report.query import ReportError
from tdrg.tracking import open_store, studies
from tests import forkrun
from tests.test_train_cli import TINY, cli, runs_in


def paper(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return forkrun.run("tdrg.paper", list(args), cwd)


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
    mine = [c for c in claims.load() if c.experiment == "td_vs_rg_gridworld"]
    tested = [c for c in mine if c.kind != "conjunction"]
    assert [c["id"] for c in plan["claims"]] == [c.id for c in mine]
    assert plan["family"] == len(tested)
    assert plan["expected_false_verdicts"] == pytest.approx(0.05 * len(tested))
    assert [claims.from_plan(r) for r in plan["claims"]] == mine  # each claim whole, as it stood
    # power after multiplicity: at 0.05 / 46, the plan's Bonferroni level over its Holm family
    # (2 tests a claim). 38/80 within ±0.15 is out of reach within 5000 runs there (210 alone),
    # "all" at the bound 0.05 with 1.25 % exceptions needs 390 (160 alone): said, not hidden
    assert plan["family_tests"] == 2 * len(tested) == 46
    assert plan["out_of_reach"] == [
        "td_higher_under_noise_gridworld",
        "rg_values_at_threshold_gridworld",
        "rg_bad_count_gridworld",
        "td_bad_count_gridworld",
        "td_small_loss_gridworld",
        "rg_small_loss_gridworld",
    ]
    by = {r["id"]: r for r in plan["claims"]}
    assert by["rg_bad_count_gridworld"]["runs_needed"] is None
    assert by["td_bad_count_gridworld"]["runs_needed"] == 390
    assert by["central_thesis_gridworld"]["runs_needed"] == 43  # the paper's 38/80 vs 0.2
    assert "0.05 / 46" in by["central_thesis_gridworld"]["power_basis"]
    assert by["loss_not_policy_gridworld"]["reachable"] is None  # the paper gives no rho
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
    assert f"git worktree add DIR {plan['commit'].removesuffix('+dirty')}" in old.stderr


@pytest.mark.slow
def test_a_studys_runs_carry_its_tag(tmp_path: Path) -> None:
    args = ["+experiment=td_vs_rg_gridworld", "method=td", "experiment.study=gw1", *TINY]
    out = cli(tmp_path, *args, "eval.every=0")
    assert out.returncode == 0, out.stderr[-2000:]
    (run,) = runs_in(tmp_path)
    assert run.data.tags["tdrg.study"] == "gw1"


@pytest.mark.slow
def test_a_study_is_judged_by_its_plans_claims_and_leads_the_page(tmp_path: Path) -> None:
    """The plan's stored claims judge the study's group, not claims.yaml as it is now; a claims
    file edited since the plan marks every row; the page's headline is the study's tally."""
    from tdrg.report import groups, html, query, verdicts

    args = ["+experiment=td_vs_rg_gridworld", "method=td", "experiment.study=gw1", *TINY]
    out = cli(tmp_path, *args, "eval.every=0")
    assert out.returncode == 0, out.stderr[-2000:]
    uri = f"sqlite:///{tmp_path}/mlruns/mlflow.db"
    plan = study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 0)
    for row in plan["claims"]:
        if row["id"] == "td_loss_gridworld":
            row["paper"] = 1.0e-3  # the plan's claim, not the file's 1e-5
    plan["claims_sha256"] = "0" * 64  # the file has changed since
    studies.write(MlflowClient(uri), plan)
    s = query.load(uri)
    assert set(s.plans) == {"gw1"}
    (g,) = groups.groups(s)
    assert g.fields["study"] == "gw1"
    g = dataclasses.replace(g, experiments=["td_vs_rg_gridworld"])  # toy sizes
    vs, *_ = verdicts.all_verdicts(s, claims.load(), [g])
    mine = [v for v in vs if v.study == "gw1"]
    td_only = {r["id"] for r in plan["claims"] if r.get("method") == "td"}
    assert td_only and td_only <= {v.claim.id for v in mine}  # a TD run: TD's claims judged
    loss = next(v for v in mine if v.claim.id == "td_loss_gridworld")
    assert loss.claim.paper == 1.0e-3 and "0.001" in loss.paper, loss.paper
    assert "claims.yaml changed after the plan (this claim too" in loss.excluded
    other = next(v for v in mine if v.claim.id != "td_loss_gridworld")
    assert "claims.yaml changed after the plan" in other.excluded
    assert "this claim too" not in other.excluded
    page = "".join(html.headline([v for v in vs if v.verdict != verdicts.NOT_RUN]))
    assert page.startswith("<p class='headline'>Confirmatory study <b>gw1</b>")
    # the study as data (docs/results/): plan, verdicts and one row per run
    import csv

    from tdrg.report import export

    assert export.main(["--uri", uri, "--study", "gw1", "--out", str(tmp_path / "res")]) == 0
    (row,) = csv.DictReader((tmp_path / "res" / "runs.csv").open())
    assert row["method"] == "td" and row["code_version"] == identity.code_version()
    assert row["run_key"] and row["init_fingerprint"] and row["final_loss"]
    assert row["group"] == g.key and row["counted"] == "1"  # where the report put it
    assert row["eval_reward"] == "" or ":" in row["eval_reward"]
    assert json.loads((tmp_path / "res" / "plan.json").read_text())["study"] == "gw1"
    assert export.main(["--uri", uri, "--study", "nope", "--out", str(tmp_path / "x")]) == 1


def test_a_plan_lives_beside_its_store_whatever_the_folder_it_was_declared_from(
    tmp_path: Path, monkeypatch
) -> None:
    """Declared from a checkout that is later removed (gw-paper-1 was), the plan stays
    readable: its artifact is in the store's own `artifacts/`, not in `./mlruns` of the cwd."""
    import shutil

    store = tmp_path / "store"
    store.mkdir()
    elsewhere = tmp_path / "checkout"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    uri = f"sqlite:///{store}/mlflow.db"
    assert declare(uri, "gw1", 5000) == 0
    monkeypatch.chdir(tmp_path)
    shutil.rmtree(elsewhere)
    assert studies.load(open_store(uri), "gw1")["seed_base"] == 5000
    assert (store / "artifacts" / "tdrg-studies").is_dir()


def test_a_follow_up_study_declares_its_own_trials(tmp_path: Path, capsys) -> None:
    """What a "needs N" row asks for: a new study with --trials N on a fresh seed base."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = ["--uri", uri, "--declare", "more", "--scale", "quick", "--only"]
    assert report([*args, "td_vs_rg_gridworld", "--seed-base", "7000", "--trials", "30"]) == 0
    plan = studies.load(open_store(uri), "more")
    (e,) = plan["experiments"]
    assert e["trials"] == 30 and e["seeds"] == [7000, 7029]
    assert report([*args, "td_vs_rg_gridworld", "--seed-base", "8000", "--trials", "0"]) == 1
    assert "--trials must be at least 1" in capsys.readouterr().err


def test_the_declared_line_counts_every_run_of_a_presets_own_sweep(tmp_path: Path, capsys) -> None:
    """baird_target sweeps four target periods for one method: 4 runs a trial, not 1; Grid
    World's slip sweep three slips for three methods: 9 (bq-1's line said 240 where 420 ran)."""
    assert catalog.runs_per_trial("td_vs_rg_gridworld") == 2
    assert catalog.runs_per_trial("baird_target") == 4
    assert catalog.runs_per_trial("gridworld_slip") == 9
    assert catalog.runs_per_trial("nope") == 0
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = ["--uri", uri, "--declare", "b1", "--scale", "quick", "--only", "baird_target"]
    assert report([*args, "--seed-base", "700", "--trials", "3"]) == 0
    assert "quick scale, 12 runs on seeds from 700" in capsys.readouterr().out


def test_a_study_of_a_preset_beyond_the_paper_plans_the_presets_swept_within_it() -> None:
    """`--only baird_target` plans baird_target_c100's claims too (its runs are one setting of
    the sweep), at the sweep's trials; a preset no catalog lists is refused by name."""
    plan = study.build_plan("b1", "quick", ["baird_target"], 700)
    ids = {c["id"] for c in plan["claims"]}
    mine = {c.id for c in claims.load() if c.experiment in ("baird_target", "baird_target_c100")}
    assert ids == mine and "baird_target_c100_converges" in ids
    (run,) = plan["experiments"]
    assert run["experiment"] == "baird_target" and run["seeds"] == [700, 700 + run["trials"] - 1]
    with pytest.raises(ReportError, match="unknown experiment 'baird_nope'.*gridworld_slip"):
        study.build_plan("b2", "quick", ["baird_nope"], 700)


def test_the_paper_command_runs_a_preset_beyond_the_paper_only_when_named(capsys) -> None:
    from tdrg.paper import main as paper_main

    assert paper_main(["--only", "baird_gradient_td", "--scale", "quick", "--estimate"]) == 0
    out = capsys.readouterr().out
    assert "baird_gradient_td" in out and "td_vs_rg_gridworld" not in out
    assert paper_main(["--only", "baird_nope", "--estimate"]) == 2
    assert "unknown experiment 'baird_nope'" in capsys.readouterr().err
