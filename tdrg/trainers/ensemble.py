"""Offline training of K members at once (trials of one method) with stacked weights.

Each member gets the numbers of `train_offline` alone up to summation order (float64 Grid World
runs came out bitwise equal; float32 within a few 1e-6 relative after 300 steps).

Why baddbmm with (K, in, out) weights: one training step (forward, backward, fused Adam), K=4,
float32, 1 CPU thread, ms per step, min of 3, all four in one run (2-core machine under other
load: repeats of the first row moved by about 10%, e.g. loop 21.2 vs stacked 19.6):

    hidden           U     loop of K nets   vmap(functional_call)   baddbmm (out,in)   (in,out)
    [64,128,128]     2300  20.4             26.1                    23.4               20.9
    [512,1024,1024]  15    25.9             75.5                    73.8               21.8

vmap and an (out, in) layout lose to the loop: bmm returns the weight gradient transposed and
AccumulateGrad pays a strided copy of every weight each step. (in, out) plus in-place ReLU
(last column, the one used) is even or ahead. Stacking pays where per-op overhead dominates
(another run, speedup loop / stacked):

    [32,32] U=15: 3.8   [64,128,128] U=15: 2.7   U=300: 1.7   U=2300: 1.1
    [512,1024,1024] U=15: 1.06   U=300: 1.03
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import torch
from torch import nn
from tqdm.auto import tqdm

from tdrg.config import TrainConfig
from tdrg.gradients import MethodWeights
from tdrg.qnet import mlp
from tdrg.trainers.offline import (
    DivergedError,
    DivergenceGuard,
    OfflineProblem,
    descend,
    make_optimizer,
)

EnsembleLogFn = Callable[[int, int, float, float], None]  # (member, step, loss, lr)
EnsembleEvalFn = Callable[[int, list[nn.Module | None]], None]  # (step, member copies)


def _linears(net: nn.Sequential) -> list[nn.Linear]:
    """The Linear layers of an `mlp(...)` network; ValueError for any other structure."""
    mods = list(net)
    ok = len(mods) % 2 == 1 and all(
        isinstance(m, nn.Linear if i % 2 == 0 else nn.ReLU) for i, m in enumerate(mods)
    )
    if not ok:
        raise ValueError("expected a ReLU MLP as built by tdrg.qnet.mlp")
    return [m for m in mods if isinstance(m, nn.Linear)]


class StackedMLP(nn.Module):
    """K ReLU MLPs of one shape: layer l is `weight_l` (K, in, out) and `bias_l` (K, 1, out).

    (in, out) makes bmm's weight gradient contiguous; (out, in) costs a transposing copy per step.
    """

    def __init__(
        self,
        k: int,
        in_dim: int,
        hidden: Sequence[int],
        n_actions: int,
        dtype: torch.dtype = torch.float32,
        device: torch.device | None = None,
    ) -> None:
        super().__init__()
        self.k, self.in_dim, self.hidden, self.n_actions = k, in_dim, list(hidden), n_actions
        widths = [in_dim, *self.hidden, n_actions]
        self.n_layers = len(widths) - 1
        for i, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            w = torch.zeros(k, a, b, dtype=dtype, device=device)
            setattr(self, f"weight_{i}", nn.Parameter(w))
            setattr(
                self, f"bias_{i}", nn.Parameter(torch.zeros(k, 1, b, dtype=dtype, device=device))
            )

    def layer(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(weight, bias) of layer i, stacked over members."""
        return getattr(self, f"weight_{i}"), getattr(self, f"bias_{i}")

    @classmethod
    def from_members(cls, nets: Sequence[nn.Sequential]) -> StackedMLP:
        """Stack `mlp(...)` networks of identical shape, copying their parameters exactly."""
        if not nets:
            raise ValueError("need at least one member")
        layers = [_linears(n) for n in nets]
        shapes = [[tuple(lin.weight.shape) for lin in ls] for ls in layers]
        if any(s != shapes[0] for s in shapes):
            raise ValueError(f"members differ in shape: {shapes}")
        first = layers[0]
        p0 = first[0].weight
        stack = cls(
            len(nets),
            first[0].in_features,
            [lin.out_features for lin in first[:-1]],
            first[-1].out_features,
            dtype=p0.dtype,
            device=p0.device,
        )
        with torch.no_grad():
            for i in range(stack.n_layers):
                w, b = stack.layer(i)
                w.copy_(torch.stack([ls[i].weight.T for ls in layers]))
                b.copy_(torch.stack([ls[i].bias for ls in layers]).unsqueeze(1))
        return stack

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (U, in_dim), shared by all members → Q (K, U, n_actions)."""
        h = x.unsqueeze(0).expand(self.k, *x.shape)
        for i in range(self.n_layers):
            w, b = self.layer(i)
            h = torch.baddbmm(b, h, w)
            if i < self.n_layers - 1:
                h = h.relu_()  # in place: baddbmm's backward does not need its output
        return h

    def copy_member_to(self, k: int, net: nn.Sequential) -> None:
        """Write member k's current parameters into `net` (an `mlp(...)` of the same shape)."""
        with torch.no_grad():
            for i, lin in enumerate(_linears(net)):
                w, b = self.layer(i)
                lin.weight.copy_(w[k].T)
                lin.bias.copy_(b[k, 0])

    def member(self, k: int) -> nn.Sequential:
        """An independent `mlp(...)` holding member k's current parameters.

        Built on the meta device, so it leaves torch's global RNG untouched (as `train_offline`).
        """
        w0 = self.weight_0
        with torch.device("meta"):
            net = mlp(self.in_dim, self.hidden, self.n_actions)
        net = net.to_empty(device=w0.device).to(w0.dtype)
        self.copy_member_to(k, net)
        return net

    @torch.no_grad()
    def freeze_member(self, k: int, opt: torch.optim.Optimizer) -> None:
        """Zero member k's parameters and Adam moments: with zero gradients it stays put."""
        for p in self.parameters():
            p[k].zero_()
            for v in opt.state.get(p, {}).values():
                if isinstance(v, torch.Tensor) and v.shape == p.shape:
                    v[k].zero_()


def train_ensemble(
    nets: list[nn.Sequential],
    problem: OfflineProblem,
    weights: MethodWeights,
    cfg: TrainConfig,
    device: torch.device,
    on_log: EnsembleLogFn | None = None,
    on_eval: EnsembleEvalFn | None = None,
    eval_every: int = 0,
    desc: str = "ensemble",
) -> list[float | DivergedError]:
    """`train_offline` for every member at once; returns each final loss or its DivergedError.

    One Adam over the stacked parameters (elementwise, so K independent Adams) descends the sum
    of the members' losses. `on_log(k, step, loss, lr)` per live member every `cfg.log_every`
    steps and after the last; `on_eval(step, members)` with member copies (None once diverged)
    every `eval_every` steps (if > 0) and after the last. A member that diverges (checked at log
    steps, as alone) is left in `nets` as it was then and frozen; the others are unaffected.
    The trained parameters are copied back into `nets`.
    """
    stack = StackedMLP.from_members(nets)
    k_all = stack.k
    opt, sched = make_optimizer(stack, cfg, device)
    guards = [DivergenceGuard(cfg.max_loss_ratio) for _ in range(k_all)]
    results: list[float | DivergedError | None] = [None] * k_all
    live = list(range(k_all))
    live_idx: torch.Tensor | None = None  # None while every member is live
    to_freeze: list[int] = []  # frozen after this step's update: its graph needs the weights

    def kill(k: int, err: DivergedError) -> None:
        nonlocal live_idx
        results[k] = err
        stack.copy_member_to(k, nets[k])  # where train_offline would have stopped
        to_freeze.append(k)
        live.remove(k)
        live_idx = torch.tensor(live, dtype=torch.long, device=stack.weight_0.device)

    def check(values: list[float], step: int, lr: float) -> None:
        for k in list(live):
            try:
                guards[k].check(values[k], step)
            except DivergedError as err:
                kill(k, err)
                continue
            if on_log is not None:
                on_log(k, step, values[k], lr)

    def members() -> list[nn.Module | None]:
        return [stack.member(k) if k in live else None for k in range(k_all)]

    bar = tqdm(total=cfg.steps, desc=desc, unit="step", disable=not cfg.progress, mininterval=1.0)
    try:
        for step in range(cfg.steps):
            losses = problem.loss(stack, weights)
            if step % cfg.log_every == 0:
                lr = opt.param_groups[0]["lr"]
                values = losses.tolist()
                check(values, step, lr)
                shown = [values[k] for k in live]
                best = min(shown) if shown else math.nan
                bar.set_postfix(live=len(live), loss=f"{best:.3g}", lr=f"{lr:.2g}", refresh=False)
            if not live:
                break
            if on_eval is not None and eval_every > 0 and step % eval_every == 0:
                on_eval(step, members())
            total = losses.sum() if live_idx is None else losses[live_idx].sum()
            descend(total, opt, sched)
            for k in to_freeze:
                stack.freeze_member(k, opt)
            to_freeze.clear()
            bar.update(1)
    finally:
        bar.close()
    if live:
        with torch.no_grad():
            finals = problem.loss(stack, weights).tolist()
        for k in list(live):
            results[k] = finals[k]
        check(finals, cfg.steps, opt.param_groups[0]["lr"])
        for k in live:
            stack.copy_member_to(k, nets[k])
        if on_eval is not None:
            on_eval(cfg.steps, members())
    assert all(r is not None for r in results)
    return results  # type: ignore[return-value]


FITS_WORK = 2e7
"""`ensemble_fits` threshold on params x (U + 50): about where stacking stops paying 1.5x."""


def ensemble_fits(cfg: TrainConfig, feature_dim: int, n_actions: int, u_rows: int) -> bool:
    """Whether stacking members clearly beats a loop on CPU: per-member work params x (U + 50)
    under 2e7 (the + 50 stands for Adam's per-parameter cost, in rows).

    Measured (module docstring): 1.7k params, U=15 and 26k, U=15 or 300 stack (1.7-3.8x faster);
    26k, U=2300 and 1.6M params at any U do not (1.03-1.1x, not worth K x the memory).
    """
    widths = [feature_dim, *cfg.hidden, n_actions]
    params = sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:], strict=True))
    return params * (u_rows + 50) < FITS_WORK
