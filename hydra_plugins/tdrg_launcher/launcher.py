"""`hydra/launcher: tdrg_joblib`: the joblib launcher where a dead worker is not fatal."""

from __future__ import annotations

from collections.abc import Sequence

from hydra.core.utils import JobReturn
from hydra_plugins.hydra_joblib_launcher.joblib_launcher import JoblibLauncher


class SurvivingJoblibLauncher(JoblibLauncher):
    """Hydra's `JoblibLauncher` with one process per job (tdrg/run/launcher.py says why)."""

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        from tdrg.run.launcher import launch

        return launch(self, job_overrides, initial_job_idx)
