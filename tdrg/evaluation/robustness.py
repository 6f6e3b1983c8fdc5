"""Parameter-noise robustness: the greedy reward of θ' = θ + α·ε against α, ε ~ N(0, I).

Each draw d has one noise direction ε_d, used at every α (common random numbers: the curve of
a draw shows one direction at growing scale, and differences between α are not noise). ε_d
depends on (seed, draw) and the parameter shapes only, so the TD and RG nets of one trial
(same architecture) are perturbed by exactly the same noise.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
import torch
from torch import nn

from tdrg.config import DEFAULT_ALPHAS

ScoreFn = Callable[[nn.Module], float]


def noise_seed(seed: int, draw: int) -> int:
    """A 63-bit generator seed from (seed, draw) alone."""
    words = np.random.SeedSequence([seed, draw]).generate_state(2, dtype=np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])


def direction(net: nn.Module, generator: torch.Generator) -> list[torch.Tensor]:
    """ε ~ N(0, I), one tensor per parameter in `parameters()` order, in the net's dtype/device.

    Drawn in float64 on the CPU and then cast, so it does not depend on the net's dtype or device.
    """
    return [
        torch.randn(p.shape, generator=generator, dtype=torch.float64).to(p.device, p.dtype)
        for p in net.parameters()
    ]


def perturb_into(out: nn.Module, net: nn.Module, eps: list[torch.Tensor], alpha: float) -> None:
    """Set the parameters of `out` (a copy of `net`) to θ + α·ε in place."""
    with torch.no_grad():
        for q, p, e in zip(out.parameters(), net.parameters(), eps, strict=True):
            q.copy_(p).add_(e, alpha=alpha)


def perturbed(net: nn.Module, alpha: float, generator: torch.Generator) -> nn.Module:
    """A copy of `net` with α·ε added, ε drawn from `generator`; `net` is untouched."""
    out = copy.deepcopy(net)
    perturb_into(out, net, direction(net, generator), alpha)
    return out


def perturbation_curve(
    net: nn.Module,
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    draws: int = 5,
    seed: int = 0,
    score: ScoreFn | None = None,
    score_many: Callable[[list[nn.Module]], list[float]] | None = None,
) -> pd.DataFrame:
    """Score `draws` perturbed copies of `net` per α: a DataFrame with columns alpha, draw, reward.

    α = 0 scores an unperturbed copy once and repeats it for every draw (all draws are the
    same net then), so it equals `score(net)` exactly for a deterministic score. `score_many`,
    if given, scores all draws of one α in one call (it must agree with `score` net by net).
    The `draws` copies and directions are made once and refilled for each α.
    """
    if score is None:
        raise ValueError("perturbation_curve needs a score(net) -> float function")
    rows: list[tuple[float, int, float]] = []
    copies = [copy.deepcopy(net) for _ in range(draws)]
    eps = [direction(net, torch.Generator().manual_seed(noise_seed(seed, d))) for d in range(draws)]
    for alpha in alphas:
        if alpha == 0:
            perturb_into(copies[0], net, eps[0], 0.0)
            base = float(score(copies[0]))
            rows += [(0.0, d, base) for d in range(draws)]
            continue
        for c, e in zip(copies, eps, strict=True):
            perturb_into(c, net, e, alpha)
        scores = score_many(copies) if score_many is not None else [score(c) for c in copies]
        rows += [(float(alpha), d, float(r)) for d, r in enumerate(scores)]
    return pd.DataFrame(rows, columns=["alpha", "draw", "reward"])
