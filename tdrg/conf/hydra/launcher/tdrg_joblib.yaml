# Hydra's joblib launcher (its options: n_jobs, ...), worker processes that take the jobs in turn, so that one worker
# killed from outside (the OOM killer) is not the end of the sweep (tdrg/run/launcher.py).
defaults:
  - joblib
_target_: hydra_plugins.tdrg_launcher.launcher.SurvivingJoblibLauncher
