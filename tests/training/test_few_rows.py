"""The few-rows MLP path gives net(x)'s values and gradients, and is used only where it applies."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from tdrg.qnet import build_qnet
from tdrg.training.few_rows import MAX_ROWS, _ReluMLP, linear_layers, mlp_forward


def grads(net: nn.Module, loss: torch.Tensor) -> list[torch.Tensor]:
    return list(torch.autograd.grad(loss, list(net.parameters())))


@pytest.mark.parametrize(("dtype", "tol"), [(torch.float64, 1e-12), (torch.float32, 1e-5)])
@pytest.mark.parametrize("hidden", [[16], [32, 64, 48]])
def test_values_and_gradients_equal_nn_linear(dtype, tol, hidden) -> None:
    net = build_qnet(15, hidden, 4, seed=1, dtype=dtype)
    x = torch.randn(15, 15, generator=torch.Generator().manual_seed(0), dtype=dtype)
    w = torch.randn(15, 4, generator=torch.Generator().manual_seed(1), dtype=dtype)
    ref, fast = net(x), mlp_forward(net, x)
    assert fast.grad_fn is not None and "ReluMLP" in type(fast.grad_fn).__name__
    torch.testing.assert_close(fast, ref, rtol=tol, atol=tol)

    # a loss that is not symmetric in the outputs, with a max like the Bellman target's
    def loss(q: torch.Tensor) -> torch.Tensor:
        return ((q * w).sum(1) - q.max(1).values).square().mean()

    for g_fast, g_ref in zip(grads(net, loss(fast)), grads(net, loss(ref)), strict=True):
        assert ((g_fast - g_ref).norm() / g_ref.norm()).item() < tol


def test_falls_back_to_the_module_where_it_does_not_apply() -> None:
    net = build_qnet(4, [8], 2, seed=0, dtype=torch.float64)
    many = torch.zeros(MAX_ROWS + 1, 4, dtype=torch.float64)
    assert "ReluMLP" not in type(mlp_forward(net, many).grad_fn).__name__
    wants_dx = torch.zeros(3, 4, dtype=torch.float64, requires_grad=True)
    assert "ReluMLP" not in type(mlp_forward(net, wants_dx).grad_fn).__name__
    assert linear_layers(nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 2))) is None
    assert linear_layers(nn.Sequential(nn.Linear(4, 8, bias=False))) is None
    assert linear_layers(net) == [net[0], net[2]]


def test_no_grad_forward_is_the_same_function() -> None:
    net = build_qnet(4, [8, 8], 3, seed=2, dtype=torch.float64)
    x = torch.randn(5, 4, dtype=torch.float64)
    params = [t for m in linear_layers(net) for t in (m.weight, m.bias)]
    with torch.no_grad():
        torch.testing.assert_close(_ReluMLP.apply(x, *params), net(x), rtol=1e-12, atol=1e-12)
