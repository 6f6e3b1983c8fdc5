"""The compute kind a run records, and a resume on another kind told in one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import torch

from tdrg.report.html import compute_kinds
from tdrg.run.compute import changed, compute_kind
from tdrg.tracking.names import TAG_COMPUTE, column
from tests.test_faults import SHORT, start
from tests.test_resume_cli import wait_for_checkpoints
from tests.test_train_cli import runs_in


def test_cpu_kind_names_capability_and_blas() -> None:
    kind = compute_kind(torch.device("cpu"))
    _, capability, blas = kind.split(" ")
    assert capability == torch.backends.cpu.get_cpu_capability() and blas != ""


def test_changed_reads_the_last_kind_of_a_resumed_run() -> None:
    assert not changed(None, "cpu AVX2 mkl") and not changed("cpu AVX2 mkl", "cpu AVX2 mkl")
    assert changed("cpu AVX2 mkl", "cpu AVX512 mkl")
    assert not changed("cpu AVX2 mkl → cpu AVX512 mkl", "cpu AVX512 mkl")


def test_a_group_lists_every_kind_its_runs_trained_on() -> None:
    runs = pd.DataFrame({column(TAG_COMPUTE): ["cpu AVX2 mkl", "cpu AVX2 mkl → cpu AVX512 mkl"]})
    assert compute_kinds(runs) == ["cpu AVX2 mkl", "cpu AVX512 mkl"]
    assert compute_kinds(pd.DataFrame({"x": [1]})) == []


@pytest.mark.slow
def test_a_resume_on_another_cpu_capability_says_so_and_goes_on(tmp_path: Path) -> None:
    """AVX-512 to AVX2 (ATEN_CPU_CAPABILITY): both draw the same initial weights, so the run
    resumes; without vector kernels (DEFAULT) torch's `uniform_` rounds the init differently
    and the init-fingerprint check refuses the resume instead."""
    native = torch.backends.cpu.get_cpu_capability()
    if native != "AVX512":
        pytest.skip("needs an AVX-512 CPU: AVX2 is the one step down that keeps the init")
    proc = start(tmp_path, *SHORT)
    wait_for_checkpoints(tmp_path, 1, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    env = {**os.environ, "ATEN_CPU_CAPABILITY": "avx2"}  # another kernel path, same machine
    again = subprocess.run(
        [sys.executable, "-m", "tdrg.train", *SHORT],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert again.returncode == 0, again.stderr[-2000:]
    out = again.stdout + again.stderr
    assert "resumed at step" in out
    lines = [ln for ln in out.splitlines() if "resumes on cpu AVX2" in ln]
    assert len(lines) == 1 and f"trained so far on cpu {native}" in lines[0], out[-2000:]
    (run,) = runs_in(tmp_path)
    assert run.info.status == "FINISHED"
    blas = compute_kind(torch.device("cpu")).split()[-1]
    assert run.data.tags[TAG_COMPUTE] == f"cpu AVX512 {blas} → cpu AVX2 {blas}"
