"""Stacked trials: members match training alone, divergence is per member."""

from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from tdrg.config import TrainConfig
from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.gridworld import GridWorld
from tdrg.training.gradients import method_weights
from tdrg.training.loop import DivergedError
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.qnet import build_qnet, fingerprint
from tdrg.training.stacked import StackedMLP
from tests.training.helpers import train_ensemble, train_offline
from tests.training.rounding import loss_and_grad_bound

CPU = torch.device("cpu")
HIDDEN = [32, 32]
SEEDS = (0, 1, 2)
DTYPES = [torch.float32, torch.float64]
LOSS_RTOL = {torch.float32: 1e-5, torch.float64: 1e-9}
PARAM_ATOL = {torch.float32: 1e-4, torch.float64: 1e-9}

Log = list[tuple[int, float, float]]


def cfg(**kw) -> TrainConfig:
    base = dict(
        steps=300,
        lr=1e-3,
        lr_decay=0.5,
        lr_decay_every=100,
        hidden=HIDDEN,
        log_every=10,
        progress=False,
    )
    return TrainConfig(**{**base, **kw})


def grid_problem(dtype: torch.dtype) -> OfflineProblem:
    env = GridWorld()
    return OfflineProblem.build(distinct(grid_dataset(env)), env, 0.95, "bootstrap", CPU, dtype)


def nets(dtype: torch.dtype, seeds=SEEDS) -> list[nn.Sequential]:
    return [build_qnet(15, HIDDEN, 4, seed=s, dtype=dtype) for s in seeds]


def alone(
    net: nn.Sequential, problem: OfflineProblem, method: str, c: TrainConfig
) -> tuple[float | DivergedError, Log]:
    """Train one member with `train_offline`: its final loss (or error) and its log."""
    log: Log = []
    try:
        final: float | DivergedError = train_offline(
            net, problem, method_weights(method), c, CPU, on_log=lambda *a: log.append(a)
        )
    except DivergedError as err:
        final = err
    return final, log


def together(
    members: list[nn.Sequential], problem: OfflineProblem, method: str, c: TrainConfig
) -> tuple[list[float | DivergedError], list[Log]]:
    """Train members with `train_ensemble`: results and one log per member."""
    logs: list[Log] = [[] for _ in members]
    results = train_ensemble(
        members,
        problem,
        method_weights(method),
        c,
        CPU,
        on_log=lambda k, *a: logs[k].append(a),
    )
    return results, logs


def assert_same_log(a: Log, b: Log, rtol: float) -> None:
    assert [s for s, _, _ in a] == [s for s, _, _ in b]
    assert [lr for _, _, lr in a] == [lr for _, _, lr in b]
    for (_, x, _), (_, y, _) in zip(a, b, strict=True):
        assert x == pytest.approx(y, rel=rtol)


def assert_close_params(a: nn.Module, b: nn.Module, atol: float) -> None:
    for p, q in zip(a.parameters(), b.parameters(), strict=True):
        assert p.dtype == q.dtype and p.shape == q.shape
        torch.testing.assert_close(p, q, atol=atol, rtol=0)


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("dtype", DTYPES)
def test_stacked_forward_equals_members(dtype: torch.dtype) -> None:
    members = nets(dtype)
    stack = StackedMLP.from_members(members)
    x = torch.randn(23, 15, dtype=dtype, generator=torch.Generator().manual_seed(0))
    q = stack(x)
    assert q.shape == (3, 23, 4) and q.dtype == dtype
    tol = 1e-6 if dtype == torch.float32 else 1e-12
    for k, net in enumerate(members):
        torch.testing.assert_close(q[k], net(x), atol=tol, rtol=tol)
    assert stack.weight_0.shape == (3, 15, 32) and stack.bias_0.shape == (3, 1, 32)


def test_from_members_rejects_mismatched_shapes() -> None:
    with pytest.raises(ValueError, match="differ in shape"):
        StackedMLP.from_members([build_qnet(15, [32], 4, 0, torch.float32), *nets(torch.float32)])
    with pytest.raises(ValueError, match="ReLU MLP"):
        StackedMLP.from_members([nn.Sequential(nn.Linear(15, 4), nn.Tanh(), nn.Linear(4, 4))])


def first_step(
    members: list[nn.Sequential], problem: OfflineProblem, method: str, stacked: bool
) -> list[tuple[float, list[torch.Tensor]]]:
    """Each member's step-0 loss and gradient (in `nn.Linear`'s layout), stacked or alone."""
    weights, out = method_weights(method), []
    if not stacked:
        for net in members:
            (loss,) = OfflineLearner([net], problem, weights, cfg(), CPU).losses(0)
            loss.backward()
            out.append((loss.item(), [p.grad.clone() for p in net.parameters()]))
        return out
    learner = OfflineLearner(members, problem, weights, cfg(), CPU)
    losses = learner.losses(0)
    losses.sum().backward()
    stack = learner.model
    for k in range(len(members)):
        grads = []
        for i in range(stack.n_layers):
            w, b = stack.layer(i)
            grads += [w.grad[k].T, b.grad[k, 0]]
        out.append((losses[k].item(), grads))
    return out


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("method", ["td", "rg"])
def test_one_float32_step_matches_alone_within_rounding(method: str, threads: int) -> None:
    """Stacked and alone compute the same float32 arithmetic in another summation order: the
    step's loss and every gradient element agree within the a-priori rounding bound
    (tests/training/rounding.py), whatever kernels the CPU picks; `threads` changes the stacked
    side's kernel path on purpose."""
    dtype = torch.float32
    problem = grid_problem(dtype)
    singles = first_step(nets(dtype), problem, method, stacked=False)
    torch.set_num_threads(threads)
    together_ = first_step(nets(dtype), problem, method, stacked=True)
    exact = first_step(
        [n.double() for n in nets(dtype)], grid_problem(torch.float64), method, False
    )
    for net, (la, ga), (ls, gs), (le, ge) in zip(
        nets(dtype), singles, together_, exact, strict=True
    ):
        bound = loss_and_grad_bound(net, problem, method_weights(method), dtype)
        assert bound.branch_margin > 1  # no ReLU or max flips within rounding: the bound applies
        assert bound.loss < 1e-2 * le  # worst case over every order: loose, still a check
        assert abs(ls - la) <= bound.loss
        assert abs(la - le) <= bound.loss / 2  # one evaluation against exact: half the bound
        for a, b, e, tol in zip(ga, gs, ge, bound.grads, strict=True):
            assert bool(((a.double() - b.double()).abs() <= tol).all())
            assert bool(((a.double() - e).abs() <= tol / 2).all())
            assert float(tol.max()) < 5e-2 * float(e.abs().max())


@pytest.mark.parametrize("method", ["td", "rg"])
def test_members_match_training_alone(method: str) -> None:
    """300 steps in float64, where rounding stays far below the tolerance. In float32 no
    tolerance can be promised over many RG steps: its dynamics amplify the first steps'
    rounding differences (3.9e-4 relative after 300 steps on AVX-512, a few 1e-6 on AVX2), so
    the float32 equivalence is the one-step test above."""
    dtype = torch.float64
    problem, c = grid_problem(dtype), cfg()
    singles = [(net, *alone(net, problem, method, c)) for net in nets(dtype)]
    members = nets(dtype)
    results, logs = together(members, problem, method, c)
    for k, (net, final, log) in enumerate(singles):
        assert isinstance(final, float) and isinstance(results[k], float)
        assert results[k] == pytest.approx(final, rel=LOSS_RTOL[dtype])
        assert log[-1][0] == c.steps and logs[k][-1][1] == results[k]
        assert_same_log(logs[k], log, LOSS_RTOL[dtype])
        assert_close_params(members[k], net, PARAM_ATOL[dtype])  # copied back into `nets`
    assert logs[0][-1][1] < logs[0][0][1]  # it trained


@pytest.mark.parametrize("dtype", DTYPES)
def test_nan_member_leaves_the_others_unchanged(dtype: torch.dtype) -> None:
    problem, c = grid_problem(dtype), cfg()
    clean = nets(dtype)
    ref, ref_logs = together(clean, problem, "rg", c)
    members = nets(dtype)
    with torch.no_grad():
        members[1][0].bias[0] = math.nan
    results, logs = together(members, problem, "rg", c)
    assert isinstance(results[1], DivergedError) and "loss is nan at step 0" in str(results[1])
    assert logs[1] == [] and torch.isnan(members[1][0].bias[0])  # left as it diverged
    for k in (0, 2):
        assert results[k] == pytest.approx(ref[k], rel=LOSS_RTOL[dtype])
        assert_same_log(logs[k], ref_logs[k], LOSS_RTOL[dtype])
        assert_close_params(members[k], clean[k], PARAM_ATOL[dtype])


def test_runaway_member_diverges_as_it_would_alone() -> None:
    """TD at lr 1e-2: seed 1's loss triples (alone it trips a 2x guard), seeds 0 and 2 stay low."""
    dtype = torch.float64
    problem, c = grid_problem(dtype), cfg(lr=1e-2, max_loss_ratio=2.0)
    singles = [(net, *alone(net, problem, "td", c)) for net in nets(dtype)]
    assert [isinstance(f, DivergedError) for _, f, _ in singles] == [False, True, False]
    members = nets(dtype)
    seen: list[tuple[int, list[bool]]] = []
    logs: list[Log] = [[] for _ in members]
    results = train_ensemble(
        members,
        problem,
        method_weights("td"),
        c,
        CPU,
        on_log=lambda k, *a: logs[k].append(a),
        on_eval=lambda s, ms: seen.append((s, [m is None for m in ms])),
        eval_every=50,
    )
    for k, (net, final, log) in enumerate(singles):
        assert type(results[k]) is type(final)
        assert_same_log(logs[k], log, LOSS_RTOL[dtype])
        assert_close_params(members[k], net, PARAM_ATOL[dtype])
    assert str(results[1]) == str(singles[1][1])
    died = logs[1][-1][0] + c.log_every
    assert [s for s, _ in seen] == [0, 50, 100, 150, 200, 250, 300]
    assert all(dead == [False, s >= died, False] for s, dead in seen)


def test_all_members_diverging_ends_the_run() -> None:
    seen: list[int] = []
    members = nets(torch.float32, seeds=(0, 1))
    results = train_ensemble(
        members,
        grid_problem(torch.float32),
        method_weights("td"),
        cfg(steps=50, lr=1e30, lr_decay=1.0, log_every=1),
        CPU,
        on_eval=lambda s, ms: seen.append(s),
    )
    assert all(isinstance(r, DivergedError) for r in results) and seen == []


def test_member_is_an_independent_copy() -> None:
    dtype = torch.float64
    problem, c = grid_problem(dtype), cfg(steps=100)
    single = nets(dtype)[1]
    alone(single, problem, "rg", c)
    members = nets(dtype)
    stack = StackedMLP.from_members(members)
    copy = stack.member(1)
    assert fingerprint(copy) == fingerprint(members[1])  # exact copy of the initial member
    with torch.no_grad():
        for p in copy.parameters():
            p.add_(1.0)
    assert fingerprint(stack.member(1)) == fingerprint(members[1])  # the stack is untouched

    finals: list[nn.Module | None] = []
    train_ensemble(
        members, problem, method_weights("rg"), c, CPU, on_eval=lambda s, ms: finals.extend(ms)
    )
    trained = finals[1]
    assert trained is not None and trained is not members[1]
    assert fingerprint(trained) == fingerprint(members[1])  # the end state, copied back exactly
    assert_close_params(trained, single, PARAM_ATOL[dtype])  # equal up to summation order
