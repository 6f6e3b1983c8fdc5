"""How a job's failure reaches the CLI: its error and the MLflow runs it opened (a light import)."""

from __future__ import annotations

from typing import Any


class JobFailed(Exception):
    """A job's failure with the ids of the MLflow runs it opened (what the CLI points to).

    `error` is what went wrong (also the `__cause__`); the message is its message."""

    def __init__(self, error: BaseException, run_ids: list[str]) -> None:
        super().__init__(str(error))
        self.error, self.run_ids = error, list(run_ids)

    def __reduce__(self) -> tuple[Any, ...]:  # a launcher's worker sends it to its parent
        return (type(self), (self.error, self.run_ids))
