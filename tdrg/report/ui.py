"""`python -m tdrg.report.ui`: print the link to each tdrg experiment's runs table, opened on
the comparison's view (`make ui` prints these before serving).

Each tdrg experiment is (re)marked as model training, with its description and its shared view
(tdrg/tracking/view.py, env read from its runs), so that a store made before these existed
opens the same way.
"""

from __future__ import annotations

import argparse
import sys

from tdrg.config import DEFAULT_STORE_URI
from tdrg.tracking.names import REPORT_EXPERIMENT, STUDIES_EXPERIMENT, VIEW_KEY, sqlite_path


def runs_link(base: str, experiment_id: str, view: bool = True) -> str:
    """The runs table of an experiment in MLflow 3's model-training mode (not GenAI), on the
    tdrg view."""
    query = "workflowType=machine_learning"
    if view:
        query += f"&viewStateShareKey={VIEW_KEY}"
    return f"{base}/#/experiments/{experiment_id}/runs?{query}"


def _env_of(client, experiment_id: str) -> str | None:
    runs = client.search_runs([experiment_id], max_results=1)
    return runs[0].data.params.get("env.name") if runs else None


def links(uri: str, base: str) -> list[tuple[str, str]]:
    from mlflow.tracking import MlflowClient

    from tdrg.tracking.runs import experiment_tags, refresh_experiment_tags
    from tdrg.tracking.store_setup import rehome

    db = sqlite_path(uri)
    if db is not None and not db.exists():
        return []
    if db is not None:
        rehome(db)  # a moved or copied store: the UI finds its artifacts again
    client = MlflowClient(uri)
    out = []
    for e in client.search_experiments():
        if not e.name.startswith("tdrg-"):
            continue
        training = e.name not in (REPORT_EXPERIMENT, STUDIES_EXPERIMENT)
        env = _env_of(client, e.experiment_id) if training else None
        refresh_experiment_tags(client, e, experiment_tags(e.name, env))
        out.append((e.name, runs_link(base, e.experiment_id, view=training)))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tdrg.report.ui")
    p.add_argument("--uri", default=DEFAULT_STORE_URI)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", default="5000")
    a = p.parse_args(argv)
    found = links(a.uri, f"http://{a.host}:{a.port}")
    if not found:
        print(f"no tdrg experiments in {a.uri} yet (try `make demo`)")
    for name, url in found:
        print(f"  {name:24s} {url}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
