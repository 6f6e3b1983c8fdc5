"""Bounds before work: a job whose networks cannot fit the device is refused before any store
call, with the estimate that says why (its trials × its network's size)."""

from __future__ import annotations

import torch

from tdrg.config import Config, ConfigError

NET_COPIES = 8
"""Copies of each trial's parameters a job holds at once: the network, its gradient, Adam's two
moments, the target / reference copy, the evaluator's and the checkpoint's copies, and one
spare. A floor: activations and the dataset come on top."""


def n_params(in_dim: int, hidden: list[int], out_dim: int) -> int:
    """Parameters of an MLP `in_dim → hidden… → out_dim` (weights and biases)."""
    dims = [in_dim, *hidden, out_dim]
    return sum(a * b + b for a, b in zip(dims, dims[1:], strict=False))


def free_bytes(device: torch.device) -> int:
    """Memory free for the job on `device` now."""
    if device.type == "cuda":
        return int(torch.cuda.mem_get_info(device)[0])
    import psutil

    return int(psutil.virtual_memory().available)


def check_fits(
    cfg: Config, in_dim: int, out_dim: int, device: torch.device, dtype: torch.dtype
) -> None:
    """Refuse a job whose trials' networks alone need more memory than `device` has free."""
    p = n_params(in_dim, list(cfg.train.hidden), out_dim)
    need = cfg.trials * p * NET_COPIES * torch.empty((), dtype=dtype).element_size()
    free = free_bytes(device)
    if need > free:
        raise ConfigError(
            f"trials={cfg.trials} needs about {need / 2**30:.1f} GiB for its networks "
            f"({cfg.trials} × {p} params × {NET_COPIES} copies), more than the "
            f"{free / 2**30:.1f} GiB free on {device}; use fewer trials per job"
        )
