"""A run's identity: the code version from the installed files (no git), unchanged by docs,
docstrings, comments and layout; the config hash without bookkeeping; the run key."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tdrg import identity
from tests.test_train_cli import TINY, cli, runs_in

FLAT = {
    "train.lr": "0.001",
    "seed": "0",
    "tracking.uri": "sqlite:///a.db",
    "experiment.trials.quick": "14",
    "experiment.note": "n",
}


def copy_of_package(tmp_path: Path) -> Path:
    root = tmp_path / "tdrg"
    shutil.copytree(identity.PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def test_code_version_ignores_docstrings_comments_layout_and_other_modules(tmp_path) -> None:
    root = copy_of_package(tmp_path)
    v0 = identity.code_version_of(root)
    assert v0 == identity.code_version()  # a copy without git: the same version
    loss = root / "training" / "gradients.py"
    edit(loss, '"""Gradient weights on', '"""Weights of the gradient on')  # a docstring
    edit(
        loss,
        "    boot = _weighted(v_next, weights.bootstrap)",
        "    boot = _weighted(v_next, weights.bootstrap)  # x",
    )
    edit(loss, "from dataclasses import dataclass\n", "from dataclasses import dataclass\n\n\n")
    (root / "report" / "stats.py").write_text("x = 1\n")  # the report computes no run's numbers
    (root / "conf" / "claims.yaml").write_text("{}\n")
    (root.parent / "README.md").write_text("a docs-only change\n")
    assert identity.code_version_of(root) == v0


def test_code_version_changes_with_what_the_code_computes(tmp_path) -> None:
    root = copy_of_package(tmp_path)
    v0 = identity.code_version_of(root)
    edit(
        root / "training" / "gradients.py",
        "return delta.square().mean(dim=-1)",
        "return delta.abs().mean(dim=-1)",
    )
    v1 = identity.code_version_of(root)
    assert v1 != v0
    (root / "envs" / "extra.py").write_text("X = 2\n")  # a new module under a numbers folder
    assert identity.code_version_of(root) not in (v0, v1)


def test_code_version_needs_no_git(tmp_path) -> None:
    """From a copy of the package outside any repository, in a fresh process: the same."""
    copy_of_package(tmp_path)
    out = subprocess.run(
        [sys.executable, "-c", "from tdrg import identity; print(identity.code_version())"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PATH": "/nonexistent", "PYTHONPATH": str(tmp_path)},  # no git on the PATH either
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == identity.code_version()


def test_config_hash_leaves_out_bookkeeping_only() -> None:
    h = identity.config_hash(FLAT)
    assert h == identity.config_hash({**FLAT, "experiment.trials.quick": "20"})  # more trials
    assert h == identity.config_hash({**FLAT, "experiment.note": "other", "resume": "False"})
    assert h == identity.config_hash({**FLAT, "tracking.uri": "http://x", "checkpoint.every": "5"})
    assert h == identity.config_hash({**FLAT, "train.progress": "False"})
    assert h != identity.config_hash({**FLAT, "seed": "1"})
    assert h != identity.config_hash({**FLAT, "train.lr": "0.01"})


def test_run_key_is_config_code_place_preset_and_stage() -> None:
    key = identity.run_key(FLAT, "c0")
    assert key == identity.run_key({**FLAT, "experiment.trials.quick": "99"}, "c0")
    others = [
        identity.run_key(FLAT, "c1"),
        identity.run_key(FLAT, "c0", place="2/4"),
        identity.run_key(FLAT, "c0", experiment="td_vs_rg_gridworld"),
        identity.run_key(FLAT, "c0", stage="continuation"),
        identity.run_key({**FLAT, "seed": "3"}, "c0"),
    ]
    assert len({key, *others}) == 6


@pytest.mark.slow
def test_more_trials_train_only_the_new_seeds(tmp_path: Path) -> None:
    """The report's advice `experiment.trials.quick=N`: the FINISHED runs are kept."""
    base = ["-m", "+experiment=td_vs_rg_gridworld", *TINY, "eval.every=0", "hydra/launcher=basic"]
    first = cli(tmp_path, *base, "experiment.trials.quick=1")
    assert first.returncode == 0, first.stderr[-2000:]
    before = {r.info.run_name: r.info.run_id for r in runs_in(tmp_path)}
    assert sorted(before) == ["rg-s0", "td-s0"]
    more = cli(tmp_path, *base, "experiment.trials.quick=2")
    assert more.returncode == 0, more.stderr[-2000:]
    after = {r.info.run_name: r.info.run_id for r in runs_in(tmp_path)}
    assert sorted(after) == ["rg-s0", "rg-s1", "td-s0", "td-s1"]  # two new runs, no third s0
    assert all(after[n] == rid for n, rid in before.items())
    assert (more.stdout + more.stderr).count("already FINISHED") == 2
