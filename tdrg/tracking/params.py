"""Which config keys a run logs as MLflow params: what defines its numbers and applies to it.

The run's `config.yaml` artifact keeps the whole resolved config (machine settings, paths,
notes); the params are what a person compares runs by. The report keys its groups by
`applicable` of a run's params (old stores logged every key), so a run and the preset it is
matched with are read the same way.
"""

from __future__ import annotations

MACHINE = (
    "tracking.",
    "checkpoint.",
    "data.cache_dir",
    "train.progress",
    "resume",
    "device",
    "threads",
    "trials",
    "eval.figures",
    "experiment.",
    "then.",
    "scale.note",
)
"""Where a run is logged, resumed, run and drawn; notes and the sweep's shape (`trials` is 1 in
every member's config; `tdrg.stacked` says it was stacked): not the run's numbers."""
DUPLICATES = ("env.gamma",)
"""`gamma` is the discount the run used (it defaults to `env.gamma`)."""
ONLINE = "setting."
ONLY = {
    "method.phi": lambda f: f.get("method.name") == "residual",
    "method.beta_ratio": lambda f: f.get("method.name") in ("tdc", "gtd2"),
    "env.layout": lambda f: f.get("env.name") == "gridworld",
    "env.encoding": lambda f: f.get("env.name") == "gridworld",
    "env.obs_scale": lambda f: f.get("env.name") != "gridworld",
    "data.exact_math": lambda f: f.get("env.name") == "acrobot",
    "data.seed": lambda f: f.get("env.name") != "gridworld",
    "data.episodes": lambda f: f.get("env.name") != "gridworld",
    "probe.": lambda f: f.get("env.name") == "cartpole",
    "eval.probe_episodes": lambda f: f.get("env.name") == "cartpole",
    "init.from_run": lambda f: bool(f.get("init.from_run")),
}
"""Keys (or prefixes) that apply only to some runs: φ to `residual`, the map and encoding to
Grid World (whose dataset is the full product, no random play), the probe to Cart Pole."""


IMPLEMENTATION = {
    "train.fused_adam": "True",
    "train.flush_denormal": "True",
    "train.plain_layout": "two_pass",
    "train.tf32": "False",
    "train.loss_floor": "0.001",
    "data.second_next": "False",
    "model.init": "default",
}
"""Implementation switches and their defaults (tdrg/config.py): logged only where a run sets
another value, so the run page lists what a researcher compares runs by (the whole config is in
`config.yaml`). `tests/tracking/test_params.py` holds these to the config's defaults."""


def _applies(key: str, flat: dict[str, str]) -> bool:
    if key.startswith(MACHINE) or key in DUPLICATES:
        return False
    if key in IMPLEMENTATION:
        return flat.get(key) != IMPLEMENTATION[key]
    if key.startswith(ONLINE) and key != "setting.name":
        return flat.get("setting.name") == "online"
    for k, rule in ONLY.items():
        if key == k or (k.endswith(".") and key.startswith(k)):
            return bool(rule(flat))
    return True


def applicable(flat: dict[str, str]) -> dict[str, str]:
    """The keys of a flattened config (dotted keys → strings) that define the run's numbers and
    apply to it."""
    return {k: v for k, v in flat.items() if _applies(k, flat)}
