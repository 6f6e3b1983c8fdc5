"""The kind of compute a run trains on: bitwise reproducibility holds only within one kind.

Float32 results are bit-identical for the same config, seed and threads on the same CPU
capability and library build; another capability (AVX2 against AVX-512) or BLAS sums in
another order (docs/reliability.md, "Determinism").
"""

from __future__ import annotations

import functools

import torch


@functools.cache
def _blas() -> str:
    if torch.backends.mkl.is_available():
        return "mkl"
    for part in torch.__config__.show().replace(",", " ").split():
        if part.startswith("BLAS_INFO="):
            return part.removeprefix("BLAS_INFO=") or "unknown"
    return "unknown"


def compute_kind(device: torch.device) -> str:
    """E.g. "cpu AVX512 mkl", or "cuda NVIDIA H100 80GB HBM3": what the numbers depend on
    beyond the config, seed and thread count."""
    if device.type == "cuda":
        return f"cuda {torch.cuda.get_device_name(device)}"
    if device.type == "cpu":
        return f"cpu {torch.backends.cpu.get_cpu_capability()} {_blas()}"
    return device.type


def changed(recorded: str | None, now: str) -> bool:
    """A run recorded on one kind continues on another (`recorded` may hold "a → b")."""
    return bool(recorded) and recorded.split(" → ")[-1] != now
