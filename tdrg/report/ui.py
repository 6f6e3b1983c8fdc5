"""`python -m tdrg.report.ui`: print the direct link to each tdrg experiment's runs table
(`make ui` prints these before serving), and mark tdrg's experiments as model training so the
MLflow UI opens them on their runs, not on the GenAI onboarding."""

from __future__ import annotations

import argparse
import sys

from tdrg.config import DEFAULT_STORE_URI
from tdrg.tracking.names import sqlite_path


def links(uri: str, base: str) -> list[tuple[str, str]]:
    from mlflow.tracking import MlflowClient

    from tdrg import tracking

    db = sqlite_path(uri)
    if db is not None and not db.exists():
        return []
    client = MlflowClient(uri)
    out = []
    for e in client.search_experiments():
        if not (e.name.startswith("tdrg-") or e.name == "tdrg-report"):
            continue
        if e.tags.get(tracking.TAG_EXPERIMENT_KIND) != tracking.EXPERIMENT_KIND:
            client.set_experiment_tag(
                e.experiment_id, tracking.TAG_EXPERIMENT_KIND, tracking.EXPERIMENT_KIND
            )
        out.append((e.name, f"{base}/#/experiments/{e.experiment_id}/runs"))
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
