"""Test-only helpers (they were in the package, which does not use them)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch
from torch import nn

from tdrg.data.transitions import Transitions
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.rollout import rollout


def episode_lengths(t: Transitions) -> list[int]:
    """Number of transitions in each episode of a random-play dataset."""
    return np.bincount(t.episodes).tolist() if len(t) else []


def greedy_return(
    net: nn.Module,
    env: PaperEnv,
    starts: np.ndarray,
    horizon: int | None = None,
    device: torch.device | str | None = None,
) -> float:
    """Mean accumulated reward of the greedy policy from `starts` (horizon: the env's)."""
    h = env.horizon if horizon is None else horizon
    return rollout(net, env, starts, h, device).mean_return


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per α: mean, std (ddof 1; NaN for one draw), min and max of the reward."""
    out = df.groupby("alpha", sort=True)["reward"].agg(["mean", "std", "min", "max"])
    return out.reset_index()
