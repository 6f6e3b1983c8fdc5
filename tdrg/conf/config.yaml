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
  - model: mlp  # the Q-function: mlp (the paper) | linear (given features: env=baird)
  - override hydra/launcher: tdrg_joblib  # joblib: one job per CPU core, a dead worker is not fatal
  - _self_

hydra:
  # A fresh folder per sweep (run): the time and a random suffix. A folder that already holds
  # anything is refused (tdrg.run.callbacks.PreflightCallback), so no job overwrites an earlier one's.
  run:
    dir: multirun/single/${tdrg.stamp:}
  sweep:
    dir: multirun/${tdrg.stamp:}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    preflight:  # unknown keys and used output folders, refused before any job starts
      _target_: tdrg.run.callbacks.PreflightCallback
    tracking_store:
      _target_: tdrg.run.callbacks.StoreCallback
