"""Typed run configuration (Hydra structured configs) and the checks Hydra cannot make."""

from __future__ import annotations

import dataclasses
import math
import secrets
import sys
import time
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.errors import CompactHydraException
from omegaconf import MISSING, DictConfig, OmegaConf

METHODS = ("td", "rg", "bsg", "residual", "rg_ds", "tdc", "gtd2", "etd")
MODELS = ("mlp", "linear")
OPTIMIZERS = ("adam", "sgd")
SETTINGS = ("offline", "online")
DEVICES = ("auto", "cpu", "cuda")
DTYPES = ("float32", "float64")
DEFAULT_STORE_URI = "sqlite:///mlruns/mlflow.db"
"""The local SQLite store every command uses unless told otherwise (`tracking.uri`, `--uri`)."""
DEFAULT_ALPHAS = (0.0, 1e-4, 3e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.3, 1.0)
"""Robustness noise scales: log-spaced from no visible effect to collapse, finer where Grid
World policies break (about 3e-3 to 3e-2 at the paper's width)."""


class ConfigError(CompactHydraException):
    """A config value is out of range; Hydra prints it as one line, without a traceback."""


@dataclass
class EnvConfig:
    """Which environment and how the network sees its states."""

    name: str = MISSING
    """gridworld | cartpole | mountaincar | acrobot, or any env added with `register_env`."""
    gamma: float = MISSING
    """The paper's discount for this env (the top-level `gamma` overrides it)."""
    obs_scale: bool = False
    """Scale classic-control features to about [-1, 1] (fixed per-env factors; not in the paper)."""
    encoding: str = "onehot"
    """State encoding: onehot | coords (Grid World) | features (Baird's classic linear features)."""
    layout: list[str] = field(default_factory=lambda: [".....", ".....", "STTTG"])
    """Grid World map: rows of . (empty) S (start) T (trap) G (goal)."""
    slip: float = 0.0
    """Grid World: with this probability in [0, 1) the action is replaced by a uniformly random
    one (0: the paper's deterministic world)."""


@dataclass
class DataConfig:
    """Which offline dataset: Grid World's full product, or the paper's random play."""

    seed: int = 0
    """Random-play seed (resets and actions); the paper's per env. Not the trial seed."""
    episodes: int = 0
    """Random-play episodes; the paper's per env."""
    exact_math: bool = False
    """Acrobot: correctly rounded sin/cos/squares (gives the paper's 13771 samples)."""
    second_next: bool = False
    """The dataset must hold several independent next states per (s, a) for double sampling
    to pair (method=rg_ds sets it; random-play datasets cannot)."""
    samples: int = 10
    """Grid World with env.slip > 0: sampled next states per (cell, action), drawn with `seed`."""
    cache_dir: str = "${oc.env:TDRG_CACHE_DIR,'~/.cache/tdrg'}"
    """Where built datasets are kept, keyed by a hash of what defines them."""


@dataclass
class MethodConfig:
    """One member of the TD/RG family: where the stop-gradients go."""

    name: str = "td"
    """td | rg | bsg (backward-semi) | residual (Baird, weight phi on the bootstrap gradient) |
    rg_ds (RG on the dataset's drawn model: the squared mean residual over the draws of each
    (s, a); training/gradients.py says why not Baird's j != k pairs) | tdc, gtd2 (gradient-TD
    with a secondary weight vector; model=linear) | etd (expected emphatic TD; env=baird)."""
    phi: float = 0.5
    """Residual weight in [0, 1]: 0 is TD, 1 is RG (used by `residual` only)."""
    terminal: str = "bootstrap"
    """bootstrap: gamma * max Q(s') even at terminal s' (the paper) | mask: no bootstrap there."""
    target_period: int = 0
    """0: bootstrap from the net itself (the paper) | C > 0: from a copy of the net refreshed every
    C steps (DQN's target network; on the residual family on both sides of the residual)."""
    beta_ratio: float = 10.0
    """tdc / gtd2: the secondary weights' step over train.lr, the book's β/α (Sutton & Barto
    2018, Figure 11.5: α = 0.005, β = 0.05)."""


@dataclass
class ModelConfig:
    """Which Q-function: the paper's ReLU MLP, or a linear Q on the env's given features."""

    name: str = "mlp"
    """mlp (`train.hidden` wide) | linear (Q(s, .) = phi(s) W, no bias; env.encoding=features)."""
    init: str = "default"
    """default (torch's init under the seed) | book (model=linear on env=baird: every action's
    weights start at Sutton & Barto's w0 = (1, 1, 1, 1, 1, 1, 10, 1), their Figure 11.2)."""


@dataclass
class TrainConfig:
    """Optimiser, schedule and network of one run."""

    steps: int = MISSING
    """Gradient steps (full batch offline)."""
    lr: float = MISSING
    """Initial Adam learning rate."""
    lr_decay: float = MISSING
    """Multiply the learning rate by this every `lr_decay_every` steps."""
    lr_decay_every: int = MISSING
    optimizer: str = "adam"
    """adam (the paper) | sgd (plain gradient steps: the textbook expected update)."""
    hidden: list[int] = field(default_factory=lambda: [512, 1024, 1024])
    """Hidden widths of the ReLU MLP (the paper: 512, 1024, 1024)."""
    init: str = "default"
    """Weight init: default (torch's nn.Linear; the paper does not say) | xavier (Glorot-uniform
    weights, zero biases)."""
    log_every: int = 100
    """Log loss and lr every this many steps (batched into few MLflow calls)."""
    dtype: str = "float32"
    flush_denormal: bool = True
    """Flush denormals: RG drives residuals to ~1e-15 where denormal arithmetic is slow."""
    distinct_states: bool = True
    """One forward pass over the dataset's distinct states (False: `plain_layout` over N rows)."""
    plain_layout: str = "two_pass"
    """Without distinct states: two_pass (s, then s' under no_grad for TD: the paper's code) |
    joined (one pass over [s; s'])."""
    reference: bool = False
    """Plain autograd end to end: turns off distinct states, fused Adam and denormal flushing,
    so any result can be checked against the simplest code (the paper's two passes)."""
    tf32: bool = False
    """CUDA only: allow TF32 matmuls (faster, ~1e-3 relative precision; off by default)."""
    fused_adam: bool = True
    """torch's fused Adam kernel (same numbers up to rounding, several times faster on CPU)."""
    progress: bool = True
    """A progress bar with loss and steps/s (parallel sweeps show one line per job instead)."""
    max_loss_ratio: float = 1e6
    """Stop as diverged when the loss exceeds this times max(initial loss, `loss_floor`)
    (0: only NaN/inf)."""
    loss_floor: float = 1e-3
    """The smallest initial loss the divergence check scales from: a run that starts near
    zero loss (a continuation of RG at ~1e-9) may spike without being stopped."""


@dataclass
class EvalConfig:
    """What each run measures besides the loss (docs/mlflow.md lists the names)."""

    every: int = 500
    """Evaluate policy, state values and state sets every this many steps (0: at the end only)."""
    episodes: int = 10
    """Evaluation episodes, from fixed starts drawn with `seed` (Grid World: its start cell)."""
    seed: int = 10_000
    """Seed of the evaluation starts; never the dataset's."""
    horizon: int = 0
    """Steps per evaluation episode; 0: the env's default (`env.horizon`)."""
    value_snapshots: int = 10
    """Classic control: evaluation points at which V over all dataset states is stored."""
    figures: int = 4
    """Grid World: checkpoints drawn as policy/value pictures (the final one always)."""
    alphas: list[float] = field(default_factory=lambda: list(DEFAULT_ALPHAS))
    """Robustness: noise scales of theta + alpha * eps at the end of training (eps ~ N(0, I),
    one direction per draw, the same at every alpha)."""
    draws: int = 5
    """Robustness: noise draws per alpha (0: skip the robustness curve)."""
    robustness_episodes: int = 5
    """Robustness: evaluation episodes per perturbed network."""
    probe_episodes: int = 100
    """Cart Pole: fresh random-play episodes of the V > threshold probe (0: no fresh probe)."""


PROBE_SOURCES = ("dataset", "fresh")


@dataclass
class ProbeConfig:
    """Cart Pole's V > r_s/(1 − γ) count at episode ends (the paper's "100 random play" probe)."""

    episodes: str = "dataset"
    """Which episodes the `probe_*` metrics count: dataset (the run's training episodes, the
    paper's reading: its Cart Pole set is 100 random-play episodes; online: the replay buffer's
    finished episodes) | fresh (`eval.probe_episodes` unseen random-play episodes)."""
    log_both: bool = True
    """Also log each source under its own name (`probe_dataset_*`, `probe_fresh_*`)."""


@dataclass
class SettingConfig:
    """offline: full batch on the fixed dataset | online: DQN with replay, no target network."""

    name: str = "offline"
    batch_size: int = 16
    """Online: mini-batch size (the paper: Grid World 16, Cart Pole 1024)."""
    buffer_size: int = 30000
    """Online: replay buffer capacity (the paper: Grid World 30000, Cart Pole 50000)."""
    epsilon: float = 0.2
    """Online: probability of a uniformly random action (epsilon-greedy behaviour)."""
    env_steps_per_update: int = 1
    """Online: environment steps between two gradient steps."""
    warmup: int = 100
    """Online: environment steps (random actions) before the first gradient step."""
    max_episode_steps: int = 0
    """Online: time limit of a behaviour episode (truncation, not termination); 0: the env's."""


SCALES = ("quick", "mid", "paper")
"""The training scales, from the smallest budget to the paper's (conf/scale/)."""


@dataclass
class ScaleConfig:
    name: str = "quick"
    """quick: minutes on a laptop CPU, still showing the paper's phenomena | mid: offline Cart
    Pole trained until its budget-set numbers compare (conf/scale/mid.yaml) | paper: the paper's."""
    note: str = ""
    """What this scale changes for the env, and what it still shows (from the preset)."""


@dataclass
class TrackingConfig:
    """Where runs go (see docs/mlflow.md)."""

    uri: str = DEFAULT_STORE_URI
    """MLflow tracking URI; a SQLite store inside mlruns/ by default."""
    artifact_root: str = ""
    """Artifact root for experiments this store creates (local path or URI). Empty: beside a
    SQLite store, `<its folder>/artifacts` whatever the working folder; a server keeps its own."""
    experiment: str = "tdrg-${env.name}"
    retry_seconds: float = 30.0
    """On a server (http URI): give up on a call after about this long (MLflow's HTTP retries
    and timeouts are set from it); the run then spools its data locally (docs/server.md)."""
    system_metrics: bool | None = None
    """Log MLflow's system metrics (`system/…`: CPU, memory, disk, network, GPU) every 10 s.
    None: only where they tell something, off on quick scale into a local store, on at mid
    and paper scale or on a tracking server (`system_metrics_on`)."""


def system_metrics_on(tracking: TrackingConfig, scale: str) -> bool:
    """Whether a run logs system metrics: as set, else on except at quick scale into a local
    store (minutes-long runs on a laptop, where the run page would list them first)."""
    if tracking.system_metrics is not None:
        return bool(tracking.system_metrics)
    return scale != "quick" or tracking.uri.startswith(("http://", "https://"))


@dataclass
class CheckpointConfig:
    """Periodic checkpoints of a job's training, so a killed job resumes where it stopped."""

    dir: str = "mlruns/checkpoints"
    """Where checkpoints are kept (one file per job group, removed when it finishes)."""
    seconds: float = 60.0
    """Write one at the first log step this many seconds after the last (0: never by time)."""
    every: int = 0
    """Also write one every this many steps (0: by time only)."""


@dataclass
class ExperimentConfig:
    """Which paper experiment a run belongs to (`+experiment=<name>`; conf/experiment/)."""

    name: str = ""
    """The `tdrg.experiment` tag the report selects runs by ("" outside an experiment)."""
    trials: dict[str, int] = field(default_factory=dict)
    """Trials per scale (the paper's at `paper`): the sweep's seeds are seed_base … seed_base +
    trials − 1, in jobs of `trials` (the top-level key) stacked seeds each."""
    trials_reason: str = ""
    """Why the quick count is what it is (the power it buys, `python -m tdrg.report --plan`)."""
    seed_base: int = 0
    """The first seed of the sweep (`python -m tdrg.paper --seed-base N` sets it for every
    preset): held-out seeds are a base no one tuned on."""
    study: str = ""
    """The confirmatory study these runs belong to (`python -m tdrg.paper --study NAME`, the
    `tdrg.study` tag); "" for exploratory runs."""
    tuned_seeds: str = ""
    """Seeds the quick preset's settings were chosen on (e.g. "0-9"; "" for none): its default
    `seed_base` lies past them."""
    stage_steps: dict[str, int] = field(default_factory=dict)
    """Per scale: steps of the second stage (`then.steps`), where the experiment has one."""
    note: str = ""
    """What the experiment shows, and how quick scale departs from the paper."""
    steps: dict[str, int] = field(default_factory=dict)
    """Per scale: `train.steps`, for an experiment that departs from its presets' (its yaml
    sets `train.steps: ${experiment.steps.${scale.name}}`); empty: the presets'."""
    hidden: dict[str, list[int]] = field(default_factory=dict)
    """Per scale: `train.hidden`, likewise."""
    periods: dict[str, str] = field(default_factory=dict)
    """Per scale: the swept `method.target_period` values ("0,10,100"), for an experiment
    whose sweep sets `method.target_period: ${experiment.periods.${scale.name}}`."""


@dataclass
class InitConfig:
    """Where the network's initial parameters come from."""

    from_run: str = ""
    """"" (the seed's fresh init) | an MLflow run id, `runs:/<id>` or a path to a
    `state_dict.pt`: start from that run's trained model (`model/state_dict.pt`, loaded with
    weights_only=True). Adam starts fresh and the lr schedule restarts."""


@dataclass
class ThenConfig:
    """A second stage: continue each trained run's final model with another method."""

    method: str = ""
    """"" (none) | td | rg | bsg | residual: after training, start a run of this method from
    each finished run's final model (tagged `tdrg.init_run`), e.g. the paper's RG → TD."""
    steps: int = 0
    """Steps of the second stage (0: `train.steps`)."""


@dataclass
class Config:
    """One Hydra job = one training run = one MLflow run."""

    env: EnvConfig = field(default_factory=EnvConfig)
    data: DataConfig = field(default_factory=DataConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    setting: SettingConfig = field(default_factory=SettingConfig)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    probe: ProbeConfig = field(default_factory=ProbeConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    init: InitConfig = field(default_factory=InitConfig)
    then: ThenConfig = field(default_factory=ThenConfig)
    seed: int = 0
    """Trial seed: the network initialisation (offline, only that: the dataset stays the
    paper's; online it also seeds behaviour, resets and replay sampling)."""
    trials: int = 1
    """Train seeds seed … seed+trials−1 in this one job, one MLflow run each. Offline they are
    stacked into one batched program (tdrg.training.stacked); online they train one by one."""
    gamma: float = "${env.gamma}"  # type: ignore[assignment]
    """Discount factor in [0, 1); defaults to the env's."""
    device: str = "auto"
    """auto (cuda when present) | cpu | cuda."""
    threads: int = 1
    """torch CPU threads for this job (results are bitwise reproducible for a given value)."""
    resume: bool = True
    """Rerunning a job finds its runs by key (config, stack place, code): FINISHED ones are
    kept, not retrained; a KILLED one goes on from its last checkpoint, in the same MLflow run.
    False: train anew into new runs (the old checkpoint is dropped)."""


def stamp() -> str:
    """`2026-12-15_03-21-19-3f9a1c`: the time and 6 random hex digits, so two sweeps (or runs)
    started in the same second get different folders. `${tdrg.stamp:}` in config.yaml; cached
    per config, and Hydra hands the cache to every job, so all jobs of a sweep see one value."""
    return f"{time.strftime('%Y-%m-%d_%H-%M-%S')}-{secrets.token_hex(3)}"


def register() -> None:
    """Make the schema available to Hydra as `tdrg_schema` (config.yaml builds on it), and the
    `tdrg.stamp` resolver its output folders use (before Hydra resolves them)."""
    ConfigStore.instance().store(name="tdrg_schema", node=Config)
    if not OmegaConf.has_resolver("tdrg.stamp"):
        OmegaConf.register_new_resolver("tdrg.stamp", stamp, use_cache=True)
    if not OmegaConf.has_resolver("tdrg.add"):
        OmegaConf.register_new_resolver("tdrg.add", add)


def add(*values: Any) -> int:
    """`${tdrg.add:a,b}`: the sum of integers (a sweep's last seed is seed_base + trials)."""
    return sum(int(v) for v in values)


def check_fresh_dir(path: str, key: str) -> None:
    """Refuse to write jobs into a folder that already holds anything: earlier runs'
    `tdrg.output_dir` tags point at their job folders, which a second sweep would overwrite."""
    p = Path(path)
    if p.is_file() or (p.is_dir() and any(p.iterdir())):
        held = (
            sorted((x.name for x in p.iterdir()), key=lambda n: (n.startswith("."), n))[:3]
            if p.is_dir()
            else []
        )
        what = f" (holds {', '.join(held)}{', ...' if len(held) == 3 else ''})" if held else ""
        raise ConfigError(
            f"{key}={path} already exists{what}; its job folders belong to earlier runs: "
            f"name a new folder, or leave {key} at its default (a fresh folder each time)"
        )


def refuse(reason: str) -> typing.NoReturn:
    """Stop from inside a Hydra callback: print the reason as the CLI would, exit 2. Hydra turns
    a callback's exceptions into warnings and goes on; SystemExit is no Exception, it gets out."""
    print(f"tdrg: error: {reason}", file=sys.stderr)
    raise SystemExit(2)


def _choice(what: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ConfigError(f"unknown {what} {value!r}; choose one of: {', '.join(choices)}")


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


MAX_TRIALS = 1000
"""The most stacked seeds one job trains (the paper uses at most 20; a job of more sets up for
minutes, one network and one MLflow run each, before its first step)."""
MAX_SEED = 2**32 - 1
"""The largest seed a trial may get: what every generator tdrg seeds accepts (numpy's legacy
seeding, which builds the paper's datasets, takes seeds below 2**32)."""
MAX_RETRY_SECONDS = 3600.0
"""The longest a run waits on a tracking server before it spools (tdrg/tracking/spool.py)."""


def validate(cfg: Config) -> Config:
    """Range checks Hydra's type checks cannot do; raise ConfigError with a one-line reason.

    The env name is checked where envs are registered (tdrg/run/registry.py, `make_env`)."""
    _check_choices(cfg)
    _check_training(cfg)
    _check_eval(cfg)
    _check_setting(cfg)
    _check(
        0 < cfg.tracking.retry_seconds <= MAX_RETRY_SECONDS,
        f"tracking.retry_seconds must be in (0, {MAX_RETRY_SECONDS}], got "
        f"{cfg.tracking.retry_seconds}",
    )
    _check(cfg.threads > 0, f"threads must be positive, got {cfg.threads}")
    _check(cfg.seed >= 0, f"seed must be non-negative, got {cfg.seed}")
    _check(
        cfg.seed + cfg.trials - 1 <= MAX_SEED,
        f"seed must be at most {MAX_SEED} (with trials={cfg.trials}: "
        f"{MAX_SEED - cfg.trials + 1}), got {cfg.seed}",
    )
    _check(cfg.trials > 0, f"trials must be positive, got {cfg.trials}")
    _check(
        cfg.experiment.seed_base >= 0,
        f"experiment.seed_base must be non-negative, got {cfg.experiment.seed_base}",
    )
    _check(
        cfg.trials <= MAX_TRIALS,
        f"trials={cfg.trials} is more than {MAX_TRIALS} stacked seeds in one job; split the "
        f"seeds over jobs (-m seed=range(0,N,{MAX_TRIALS}) trials={MAX_TRIALS})",
    )
    _check(
        cfg.checkpoint.seconds >= 0 and cfg.checkpoint.every >= 0,
        "checkpoint.seconds and checkpoint.every must be non-negative",
    )
    _check(
        cfg.train.loss_floor >= 0,
        f"train.loss_floor must be non-negative, got {cfg.train.loss_floor}",
    )
    if cfg.then.method:
        _choice("then.method", cfg.then.method, METHODS)
        _check(cfg.then.steps >= 0, f"then.steps must be non-negative, got {cfg.then.steps}")
    _check_beyond(cfg)
    if cfg.train.reference:
        t = cfg.train
        t.distinct_states = t.fused_adam = t.flush_denormal = False
    return cfg


def _check_choices(cfg: Config) -> None:
    _choice("method", cfg.method.name, METHODS)
    _choice("setting", cfg.setting.name, SETTINGS)
    _choice("device", cfg.device, DEVICES)
    _choice("train.dtype", cfg.train.dtype, DTYPES)
    _choice("method.terminal", cfg.method.terminal, ("bootstrap", "mask"))
    _choice("train.init", cfg.train.init, ("default", "xavier"))
    _choice("env.encoding", cfg.env.encoding, ("onehot", "coords", "features"))
    _choice("model", cfg.model.name, MODELS)
    _choice("model.init", cfg.model.init, ("default", "book"))
    _choice("train.optimizer", cfg.train.optimizer, OPTIMIZERS)
    _choice("train.plain_layout", cfg.train.plain_layout, ("two_pass", "joined"))
    _choice("probe.episodes", cfg.probe.episodes, PROBE_SOURCES)


def _check_beyond(cfg: Config) -> None:
    """The options beyond the paper: a linear Q needs given features, a target network is
    offline, double sampling asks the dataset for a second next state."""
    _check(
        cfg.model.name != "linear" or cfg.env.encoding == "features",
        f"model=linear needs an env with given linear features (env.encoding=features, e.g. "
        f"env=baird); env={cfg.env.name} with encoding {cfg.env.encoding} has none",
    )
    _check(
        cfg.model.init == "default" or (cfg.model.name == "linear" and cfg.env.name == "baird"),
        f"model.init={cfg.model.init} is Baird's book setting: it needs model=linear env=baird",
    )
    _check(
        cfg.method.target_period == 0 or cfg.setting.name == "offline",
        "method.target_period > 0 is offline only (setting=offline)",
    )
    if cfg.method.name == "rg_ds":
        _check(
            cfg.train.distinct_states and not cfg.train.reference and cfg.method.target_period == 0,
            "method=rg_ds needs train.distinct_states=true and no target network",
        )
        cfg.data.second_next = True
    if cfg.method.name in ("tdc", "gtd2", "etd"):
        _check(
            cfg.model.name == "linear" and cfg.setting.name == "offline",
            f"method={cfg.method.name} is the expected update of a linear Q: it needs "
            "model=linear setting=offline (e.g. +experiment=baird_gradient_td)",
        )
        _check(
            cfg.method.target_period == 0,
            f"method={cfg.method.name} takes no target network (method.target_period=0)",
        )
        _check(
            cfg.method.name != "etd" or cfg.env.name == "baird",
            "method=etd weights rows by the followon of a fixed target policy: env=baird",
        )


def _check_training(cfg: Config) -> None:
    _check(
        math.isfinite(cfg.gamma) and 0.0 <= cfg.gamma < 1.0,
        f"gamma must be in [0, 1), got {cfg.gamma}",
    )
    _check(0.0 <= cfg.method.phi <= 1.0, f"method.phi must be in [0, 1], got {cfg.method.phi}")
    _check(
        math.isfinite(cfg.method.beta_ratio) and cfg.method.beta_ratio > 0,
        f"method.beta_ratio must be positive, got {cfg.method.beta_ratio}",
    )
    _check(
        cfg.method.target_period >= 0,
        f"method.target_period must be non-negative (0: no target network), "
        f"got {cfg.method.target_period}",
    )
    _check(
        math.isfinite(cfg.env.slip) and 0.0 <= cfg.env.slip < 1.0,
        f"env.slip must be in [0, 1), got {cfg.env.slip}",
    )
    _check(
        cfg.env.slip == 0.0 or cfg.setting.name == "offline",
        f"env.slip={cfg.env.slip} is offline only (its sampled dataset): the online Grid World "
        "is deterministic, so setting=online would train on another world than it is scored on",
    )
    _check(cfg.train.steps > 0, f"train.steps must be positive, got {cfg.train.steps}")
    _check(cfg.train.lr > 0, f"train.lr must be positive, got {cfg.train.lr}")
    _check(
        0 < cfg.train.lr_decay <= 1, f"train.lr_decay must be in (0, 1], got {cfg.train.lr_decay}"
    )
    _check(
        cfg.train.lr_decay_every > 0,
        f"train.lr_decay_every must be positive, got {cfg.train.lr_decay_every}",
    )
    _check(
        cfg.train.max_loss_ratio >= 0,
        f"train.max_loss_ratio must be non-negative, got {cfg.train.max_loss_ratio}",
    )
    _check(cfg.train.log_every > 0, f"train.log_every must be positive, got {cfg.train.log_every}")
    _check(
        len(cfg.train.hidden) > 0 and all(w > 0 for w in cfg.train.hidden),
        f"train.hidden must be positive widths, got {list(cfg.train.hidden)}",
    )


def _check_eval(cfg: Config) -> None:
    _check(cfg.eval.every >= 0, f"eval.every must be non-negative, got {cfg.eval.every}")
    _check(cfg.eval.episodes > 0, f"eval.episodes must be positive, got {cfg.eval.episodes}")
    _check(cfg.eval.horizon >= 0, f"eval.horizon must be non-negative, got {cfg.eval.horizon}")
    _check(
        cfg.eval.probe_episodes >= 0,
        f"eval.probe_episodes must be non-negative, got {cfg.eval.probe_episodes}",
    )
    _check(
        cfg.probe.episodes != "fresh" or cfg.eval.probe_episodes > 0,
        "probe.episodes=fresh needs eval.probe_episodes > 0",
    )
    _check(cfg.eval.draws >= 0, f"eval.draws must be non-negative, got {cfg.eval.draws}")
    _check(
        all(math.isfinite(a) and a >= 0 for a in cfg.eval.alphas),
        f"eval.alphas must be finite and non-negative, got {list(cfg.eval.alphas)}",
    )


def _check_setting(cfg: Config) -> None:
    st = cfg.setting
    if st.name == "online":
        _check(st.batch_size > 0, f"setting.batch_size must be positive, got {st.batch_size}")
        _check(st.buffer_size > 0, f"setting.buffer_size must be positive, got {st.buffer_size}")
        _check(0 <= st.epsilon <= 1, f"setting.epsilon must be in [0, 1], got {st.epsilon}")
        _check(st.warmup >= 0, f"setting.warmup must be non-negative, got {st.warmup}")
        _check(
            st.env_steps_per_update >= 0 and st.warmup + st.env_steps_per_update > 0,
            "setting.env_steps_per_update must be non-negative (and warmup + it positive)",
        )
        _check(
            st.max_episode_steps >= 0,
            f"setting.max_episode_steps must be non-negative, got {st.max_episode_steps}",
        )


def unknown_keys(cfg: DictConfig, schema: type = Config, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted key, schema class name) for each key of `cfg` its schema does not declare.

    A `+key=` override adds keys even to a structured config, and `to_object` would drop them
    silently. Dict-valued fields (`experiment.trials`) take any key; the top-level `hydra`
    node is Hydra's."""
    hints = typing.get_type_hints(schema)
    out: list[tuple[str, str]] = []
    for key in cfg:
        k = str(key)
        if not prefix and k == "hydra":
            continue
        if k not in hints:
            out.append((f"{prefix}{k}", schema.__name__))
            continue
        sub, node = hints[k], cfg._get_node(k)
        nested = isinstance(sub, type) and dataclasses.is_dataclass(sub)
        if nested and isinstance(node, DictConfig) and not (node._is_missing() or node._is_none()):
            out += unknown_keys(node, sub, f"{prefix}{k}.")
    return out


def check_known(cfg: DictConfig) -> None:
    """Refuse keys the schema does not know, in one line like Hydra's for `key=` overrides."""
    bad = unknown_keys(cfg)
    if bad:
        key, owner = bad[0]
        more = f" (and {len(bad) - 1} more unknown keys)" if len(bad) > 1 else ""
        raise ConfigError(
            f"Could not add '+{key}': Key '{key.rpartition('.')[2]}' not in '{owner}'{more}"
        )


def to_config(cfg: DictConfig) -> Config:
    """Resolve a composed DictConfig into a validated `Config` object."""
    check_known(cfg)  # before to_object, which would drop an unknown `+key=` silently
    obj: Any = OmegaConf.to_object(cfg)
    if not isinstance(obj, Config):  # composed without the schema (e.g. a bare yaml)
        obj = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(Config), cfg))
    return validate(obj)


def flatten(cfg: Config) -> dict[str, str]:
    """The resolved config as dotted keys → strings (MLflow params)."""
    out: dict[str, str] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{prefix}{k}.")
        else:
            out[prefix[:-1]] = str(node)

    walk(OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True), "")
    return out
