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
