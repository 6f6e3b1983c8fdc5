"""Threads, denormals, device and dtype of a job: global torch state that changes its numbers."""

from __future__ import annotations

import torch

from tdrg.config import Config, ConfigError


def setup_torch(cfg: Config) -> tuple[torch.device, torch.dtype]:
    """Threads, denormal flushing, device and dtype for this job."""
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(cfg.train.flush_denormal)  # global state: set it either way
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available (use device=auto or cpu)")
    use_cuda = cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available())
    device = torch.device("cuda" if use_cuda else "cpu")
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = cfg.train.tf32
        torch.backends.cudnn.allow_tf32 = cfg.train.tf32
    return device, getattr(torch, cfg.train.dtype)
