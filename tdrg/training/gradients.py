"""The TD / RG / BSG / residual-phi family as one Bellman loss with placed stop-gradients.

With delta = Q(s,a) - r - gamma * max Q(s',.), every method descends
    g = 2/N sum delta * (w_p * dQ(s,a) - w_b * gamma * d max Q(s',.))
TD = (1, 0), RG = (1, 1), BSG = (0, 1), residual(phi) = (1, phi). Each term x is split as
w*x + (1-w)*stopgrad(x), which leaves the loss value itself the true Bellman residual.
The gradient-TD methods (TDC, GTD2) and emphatic TD are updates, not gradients of one loss:
each is written as a surrogate whose gradient is the update, its value still the residual.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class MethodWeights:
    """Gradient weights on the prediction Q(s,a) and on the bootstrap max Q(s',.)."""

    prediction: float
    bootstrap: float


def method_weights(name: str, phi: float = 0.5) -> MethodWeights:
    """The (w_prediction, w_bootstrap) of a named method."""
    table = {
        "td": MethodWeights(1.0, 0.0),
        "rg": MethodWeights(1.0, 1.0),
        "bsg": MethodWeights(0.0, 1.0),
        "residual": MethodWeights(1.0, float(phi)),
        "rg_ds": MethodWeights(1.0, 1.0),  # RG, its bootstrap gradient on a second next state
        # semi-gradient on the prediction, with a correction (tdc, gtd2) or an emphasis (etd)
        "tdc": MethodWeights(1.0, 0.0),
        "gtd2": MethodWeights(1.0, 0.0),
        "etd": MethodWeights(1.0, 0.0),
    }
    if name not in table:
        raise ValueError(f"unknown method {name!r}; choose one of: {', '.join(table)}")
    return table[name]


def _weighted(x: torch.Tensor, w: float) -> torch.Tensor:
    """w*x + (1-w)*stopgrad(x): the value of x, a w-scaled gradient."""
    if w == 1.0:
        return x
    if w == 0.0:
        return x.detach()
    return w * x + (1.0 - w) * x.detach()


def bellman_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    weights: MethodWeights,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """Mean squared Bellman residual over the last axis; its gradient is the method's.

    q_sa: (..., N) Q(s_i, a_i); q_next: (..., N, A) Q(s'_i, .); rewards: (N,);
    bootstrap_mask: (N,) 1 where s' is bootstrapped, 0 where masked (terminal), or None.
    Leading axes (ensemble members) are kept: the result has shape (...).
    """
    v_next = _boot(q_next, None)  # gradient flows to Q(s', argmax) only
    boot = _weighted(v_next, weights.bootstrap)
    if bootstrap_mask is not None:
        boot = boot * bootstrap_mask
    delta = _weighted(q_sa, weights.prediction) - rewards - gamma * boot
    return delta.square().mean(dim=-1)


def _boot(q_next: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    # one column (a target policy's action): itself, without a reduction kernel
    v = q_next[..., 0] if q_next.shape[-1] == 1 else q_next.max(dim=-1).values
    return v if mask is None else v * mask


def target_bellman_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    t_sa: torch.Tensor,
    t_next: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    weights: MethodWeights,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """The family with target networks on both sides (t_*: the target net's Q, no gradient).

    Its gradient is w_p·2δ_f·dQ(s,a) − w_b·2γ·δ_b·d max Q(s',.), δ_f = Q(s,a) − r − γ max T(s')
    and δ_b = T(s,a) − r − γ max Q(s'): DQN's TD for (1, 0), Zhang, Boehmer & Whiteson's
    bidirectional target network for the residual family. Its value is the online net's true
    Bellman residual (what `bellman_loss` gives), so logged losses mean the same as without.
    """
    v_next, tv_next = _boot(q_next, bootstrap_mask), _boot(t_next, bootstrap_mask).detach()
    forward = (q_sa - rewards - gamma * tv_next).square()
    backward = (t_sa.detach() - rewards - gamma * v_next).square()
    descended = (weights.prediction * forward + weights.bootstrap * backward).mean(dim=-1)
    true = (q_sa - rewards - gamma * v_next).square().mean(dim=-1)
    return descended + (true - descended).detach()


def double_sample_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    groups: torch.Tensor,
    n_groups: int,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """RG on the dataset's empirical model, full batch: `groups` (N,) numbers each row's
    (s, a); its rows are draws of s'. The gradient is the mean over every pair (j, k) of draws
    of one (s, a), j = k included, of δ_j · dδ_k: the gradient of the squared mean residual per
    (s, a), weighted by its rows, i.e. exact RG on the model the draws define (its expected
    backup). Baird's independent-sample estimator (pairs j != k only) is unbiased for the true
    MSBE gradient over fresh draws, but on a fixed dataset its objective, n·m² − n·s²/(n − 1)
    per (s, a), is unbounded below (spreading V over the drawn next states lowers it without
    end), so full-batch training on it diverges; this one is biased by Var[δ] / n_g instead
    (tests/training/test_double_sampling.py shows both). The value is the mean squared sample
    residual, as every method logs."""
    delta = q_sa - rewards - gamma * _boot(q_next, bootstrap_mask)
    sums = delta.new_zeros((*delta.shape[:-1], n_groups)).index_add(-1, groups, delta)
    counts = torch.bincount(groups, minlength=n_groups).to(delta.dtype)
    msbe = (sums.square() / counts).sum(dim=-1) / delta.shape[-1]
    true = delta.square().mean(dim=-1)
    return msbe + (true - msbe).detach()


GRADIENT_TD = ("tdc", "gtd2")
"""Methods with a secondary weight vector (Sutton et al. 2009): a second linear head."""


def gradient_td_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    u_sa: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    method: str,
    beta_ratio: float,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """TDC or GTD2 in expectation over the rows, as a surrogate whose gradient is the update.

    With δ = r + γ Q(s', π) − Q(s, a), φ̄' the target policy's next features and u = wᵀφ the
    secondary head's value at (s, a), gradient descent at lr steps (Maei & Sutton's GQ(0) form)
        TDC:  θ += 2·lr·E[δ φ − γ u φ̄'],   GTD2: θ += 2·lr·E[u (φ − γ φ̄')],
        both: w += 2·lr·beta_ratio·E[(δ − u) φ],
    so lr maps to the book's α as it does for TD (2·lr = α per row) and beta_ratio is β/α.
    With w ≡ 0 TDC is TD. The value is the true mean squared residual, as every method logs.
    """
    v_next = _boot(q_next, bootstrap_mask)
    delta = q_sa - rewards - gamma * v_next  # −δ, the family's sign
    d, u = delta.detach(), u_sa.detach()
    if method == "tdc":
        primary = 2.0 * d * q_sa + 2.0 * gamma * u * v_next
    elif method == "gtd2":
        primary = 2.0 * u * (gamma * v_next - q_sa)
    else:
        raise ValueError(f"gradient-TD methods are {', '.join(GRADIENT_TD)}, not {method!r}")
    secondary = beta_ratio * (u_sa + d).square()
    surrogate = (primary + secondary).mean(dim=-1)
    true = delta.square().mean(dim=-1)
    return surrogate + (true - surrogate).detach()


def emphatic_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    emphasis: torch.Tensor,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """Expected one-step emphatic TD (Sutton, Mahmood & White 2016): semi-gradient TD with
    each row weighted by its emphasis M (N,), so it steps θ += 2·lr·E[M δ φ]; the value is
    the true mean squared residual."""
    boot = _boot(q_next, bootstrap_mask)
    weighted = (emphasis * (q_sa - rewards - gamma * boot.detach()).square()).mean(dim=-1)
    true = (q_sa - rewards - gamma * boot).square().mean(dim=-1)
    return weighted + (true - weighted).detach()
