"""K ReLU MLPs of one shape as one module: stacked trials train as one batched program.

Each member gets the numbers it gets alone up to summation order (float64 Grid World runs came
out bitwise equal; float32 within a few 1e-6 relative after 300 steps). Why this layout and
where it pays: docs/performance.md.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from tdrg.training.qnet import mlp


def _linears(net: nn.Sequential) -> list[nn.Linear]:
    """The Linear layers of an `mlp(...)` network; ValueError for any other structure."""
    mods = list(net)
    ok = len(mods) % 2 == 1 and all(
        isinstance(m, nn.Linear if i % 2 == 0 else nn.ReLU) for i, m in enumerate(mods)
    )
    if not ok:
        raise ValueError("expected a ReLU MLP as built by tdrg.training.qnet.mlp")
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

        Built on the meta device, so it leaves torch's global RNG untouched.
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
