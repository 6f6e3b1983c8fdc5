# tdrg: one Hydra job = one training run (or `trials` stacked seeds) = one MLflow run per seed.
# Compose: env × method × setting × scale (+ gamma, seed). The preset for
# (setting, env, scale) holds the hyper-parameters; see docs/presets.md. A paper experiment is
# `-m +experiment=<name>` (conf/experiment/, docs/experiments.md).
defaults:
  - tdrg_schema
  - env: gridworld
  - setting: offline
  - scale: quick
  - preset: ${setting}_${env}_${scale}
  - method: td  # after the preset: a method with its own schedule (bsg) overrides it
  - override hydra/launcher: joblib  # stock Hydra: one job per CPU core, one thread each
  - _self_

hydra:
  run:
    dir: multirun/single/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    tracking_store:
      _target_: tdrg.tracking.StoreCallback
