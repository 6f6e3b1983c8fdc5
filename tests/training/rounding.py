"""A-priori rounding-error bounds for one Bellman-loss evaluation of a ReLU MLP.

The rule (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., eq. 3.5 and
Lemma 3.1): a sum or dot product of n terms computed in floating point, in **any** order,
blocking or vector width, differs from the exact one by at most gamma_n * sum |terms|, with
gamma_n = n u / (1 - n u) and u the unit roundoff (2^-24 in float32). So two implementations of
the same arithmetic (one batched bmm against K single matmuls, AVX2 against AVX-512 kernels, one
thread or many) differ by at most twice that bound. Propagated through the network to first
order, every rounding made at one stage is bounded by that stage's gamma times the same
computation carried out on absolute values (|W|, |b|, |x|, ReLU as the identity), because every
later stage is linear in the perturbation with coefficients bounded by those absolute values.

The bound holds while both computations take the same branches: no ReLU pre-activation and no
max over next-state actions may sit within its error bound of a kink. `Bound.branch_margin`
reports how far the nearest kink is, in units of its error bound (> 1: the bound applies).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from tdrg.training.gradients import MethodWeights
from tdrg.training.offline import OfflineProblem

F64 = torch.float64


def unit_roundoff(dtype: torch.dtype) -> float:
    """u: half the machine epsilon (round to nearest)."""
    return torch.finfo(dtype).eps / 2


def gamma(n: int, dtype: torch.dtype) -> float:
    """Higham's gamma_n = n u / (1 - n u): the relative error bound of an n-term sum."""
    nu = n * unit_roundoff(dtype)
    assert nu < 1, f"gamma_{n} is undefined in {dtype}"
    return nu / (1 - nu)


@dataclass(frozen=True)
class Bound:
    """Elementwise bounds on |a - b| for two evaluations of the loss and its gradient."""

    loss: float
    grads: list[torch.Tensor]  # one per parameter, in `net.parameters()` order
    branch_margin: float


def _linears(net: nn.Sequential) -> list[nn.Linear]:
    return [m for m in net if isinstance(m, nn.Linear)]


def loss_and_grad_bound(
    net: nn.Sequential, problem: OfflineProblem, weights: MethodWeights, dtype: torch.dtype
) -> Bound:
    """The first-order bound on how far two `dtype` evaluations of `problem.loss(net)` and its
    gradient, summed in any order, may differ (twice one evaluation's distance from exact)."""
    assert problem.groups is None and problem.next_target is None and not problem.two_pass
    lins = _linears(net)
    x = problem.x.to(F64)
    n_rows, n_states = len(problem.actions), len(x)

    # forward: the exact values (for the branch margins) and the absolute-value network
    widths = [lin.in_features for lin in lins]
    stage_gamma = [gamma(n + 1, dtype) for n in widths]  # n products plus the bias
    h, a_abs, margin, acc = x, x.abs(), float("inf"), 0.0
    abs_w = [lin.weight.detach().to(F64).abs().requires_grad_() for lin in lins]
    abs_b = [lin.bias.detach().to(F64).abs().requires_grad_() for lin in lins]
    a_track = a_abs
    for i, lin in enumerate(lins):
        z = h @ lin.weight.detach().to(F64).T + lin.bias.detach().to(F64)
        a_abs = a_abs @ abs_w[i].detach().T + abs_b[i].detach()
        a_track = a_track @ abs_w[i].T + abs_b[i]
        acc += stage_gamma[i]
        if i < len(lins) - 1:
            err = 2 * acc * a_abs
            margin = min(margin, float((z.abs() / err).min()))
            h = z.relu()
        else:
            h = z
    q, q_abs, gamma_fwd = h, a_abs, acc

    s, a, nxt, r = problem.s_idx, problem.actions, problem.next_idx, problem.rewards.to(F64)
    m = torch.ones(n_rows, dtype=F64) if problem.bootstrap_mask is None else problem.bootstrap_mask
    m = m.to(F64)
    q_next = q[nxt]
    top2 = q_next.topk(2, dim=-1).values
    star = q_next.argmax(dim=-1)
    gap_err = 2 * 2 * gamma_fwd * q_abs[nxt].max(dim=-1).values
    margin = min(margin, float(((top2[:, 0] - top2[:, 1]) / gap_err).min()))

    g = problem.gamma
    d_abs = q_abs[s, a] + r.abs() + g * m * q_abs[nxt, star]  # |delta| bounded elementwise
    gamma_delta = gamma_fwd + gamma(3, dtype)  # Q(s,a) - r - gamma * m * max Q(s', .)
    mean_sq = float(d_abs.square().mean())
    loss = 2 * (2 * gamma_delta + gamma(n_rows + 1, dtype)) * mean_sq

    # gradient: 2/N sum delta * (w_p dQ(s,a) - w_b gamma m dQ(s', a*)), its absolute values
    coef = (2.0 / n_rows) * d_abs.detach()
    seed = torch.zeros(n_states, lins[-1].out_features, dtype=F64)
    seed.index_put_((s, a), coef * abs(weights.prediction), accumulate=True)
    seed.index_put_((nxt, star), coef * abs(weights.bootstrap) * g * m, accumulate=True)
    (seed * a_track).sum().backward()
    backprop = sum(gamma(lin.out_features, dtype) for lin in lins[1:])
    gamma_grad = gamma_delta + gamma_fwd + backprop + gamma(n_rows, dtype) + gamma(n_states, dtype)
    gamma_grad += gamma(4, dtype)  # the 2/N scaling, the weights and the mask
    grads: list[torch.Tensor] = []
    for w, b in zip(abs_w, abs_b, strict=True):
        grads += [2 * gamma_grad * w.grad, 2 * gamma_grad * b.grad]
    return Bound(loss=loss, grads=grads, branch_margin=margin)
