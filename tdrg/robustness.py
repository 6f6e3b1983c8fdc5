"""Parameter-noise robustness: the greedy reward of θ' = θ + α·N(0, I) against α.

The noise of a draw depends on (seed, α index, draw) and the parameter shapes only, so the TD
and RG nets of one trial (same architecture) are perturbed by exactly the same noise.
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


def noise_seed(seed: int, alpha_index: int, draw: int) -> int:
    """A 63-bit generator seed from (seed, α index, draw) alone."""
    words = np.random.SeedSequence([seed, alpha_index, draw]).generate_state(2, dtype=np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])


def perturbed(net: nn.Module, alpha: float, generator: torch.Generator) -> nn.Module:
    """A deep copy of `net` with α·N(0, I) added to every parameter; `net` is untouched.

    The noise is drawn in float64 on the CPU, parameter by parameter in `named_parameters`
    order, then cast, so it does not depend on the net's dtype or device.
    """
    out = copy.deepcopy(net)
    with torch.no_grad():
        for p in out.parameters():
            noise = torch.randn(p.shape, generator=generator, dtype=torch.float64)
            p.add_((alpha * noise).to(device=p.device, dtype=p.dtype))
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
    """
    if score is None:
        raise ValueError("perturbation_curve needs a score(net) -> float function")
    rows: list[tuple[float, int, float]] = []
    for i, alpha in enumerate(alphas):
        if alpha == 0:
            base = float(score(copy.deepcopy(net)))
            rows += [(0.0, d, base) for d in range(draws)]
            continue
        copies = [
            perturbed(net, alpha, torch.Generator().manual_seed(noise_seed(seed, i, d)))
            for d in range(draws)
        ]
        scores = score_many(copies) if score_many is not None else [score(c) for c in copies]
        rows += [(float(alpha), d, float(r)) for d, r in enumerate(scores)]
    return pd.DataFrame(rows, columns=["alpha", "draw", "reward"])


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per α: mean, std (ddof 1; NaN for one draw), min and max of the reward."""
    out = df.groupby("alpha", sort=True)["reward"].agg(["mean", "std", "min", "max"])
    return out.reset_index()
