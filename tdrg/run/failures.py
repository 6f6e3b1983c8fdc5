"""How a job's failure reaches the CLI: its error and the MLflow runs it opened (a light import)."""

from __future__ import annotations

from typing import Any


class JobFailed(Exception):
    """A job's failure with the ids of the MLflow runs it opened (what the CLI points to) and
    how each ended (`endings`: what the store recorded, for a line that claims no more).

    `error` is what went wrong (also the `__cause__`); the message is its message."""

    def __init__(
        self, error: BaseException, run_ids: list[str], endings: dict[str, str] | None = None
    ) -> None:
        super().__init__(str(error))
        self.error, self.run_ids = error, list(run_ids)
        self.endings = dict(endings or {})

    def __reduce__(self) -> tuple[Any, ...]:  # a launcher's worker sends it to its parent
        return (type(self), (self.error, self.run_ids, self.endings))

    def where(self) -> str:
        """`its MLflow run X is marked FAILED, with error.txt` (or what did happen)."""
        if not self.run_ids:
            return "no MLflow run was created"
        said = [
            f"{rid} {self.endings.get(rid, 'is marked FAILED, with error.txt')}"
            for rid in self.run_ids
        ]
        return f"its MLflow run {'; '.join(said)}"


class WorkerDied(RuntimeError):
    """A sweep job's process died (the OOM killer, a SIGKILL) before it could answer; its runs
    are marked KILLED (`run_names`). The other jobs went on (tdrg/run/launcher.py)."""

    def __init__(self, message: str, run_names: list[str], stopped: bool = False) -> None:
        super().__init__(message)
        self.message, self.run_names, self.stopped = message, list(run_names), stopped
        """stopped: the worker ended itself after a signal (its runs closed, checkpointed)."""

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.message, self.run_names, self.stopped))

    def counted(self, finished: int, dead: int, total: int) -> WorkerDied:
        """The same, with the sweep's count: what the sweep's last line says."""
        how = " (checkpointed)" if self.stopped else ""
        runs = (
            f"its runs {', '.join(self.run_names)} are marked KILLED{how}"
            if self.run_names
            else "it had no run open"
        )
        ended = "stopped" if self.stopped else "died"
        return WorkerDied(
            f"{self.message}; {runs}; {finished} of {total} jobs finished, {dead} worker"
            f"{'s' if dead > 1 else ''} {ended}; run the same command again to resume",
            self.run_names,
            self.stopped,
        )


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be written or read, said in one line (its cause, what to do)."""
