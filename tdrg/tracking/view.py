"""The runs-table view and the description each tdrg experiment carries in the MLflow UI.

MLflow 3 opens `#/experiments/<id>/runs?viewStateShareKey=<key>` with the JSON of experiment
tag `mlflow.sharedViewState.<key>`: search facets (`orderByKey`, ...) and the table and chart
state (`selectedColumns`, `compareRunCharts`, ...), the fields of the UI's own
`ExperimentPageUIState` (mlflow/server/js, checked in tests/report/test_ui_browser.py).
"""

from __future__ import annotations

import json
import uuid
from typing import Any

from tdrg.config import METHODS
from tdrg.tracking.names import (
    BAIRD_FINALS,
    FINAL_METRICS,
    LEGACY_METRICS,
    TAG_COMMIT,
    TAG_REGIME,
    TAG_VIEW,
    TIME_METRICS,
    VIEW_KEY,
)

PROBES = [
    f"probe_{src}{k}"
    for src in ("", "dataset_", "fresh_")
    for k in ("pre_terminal_above", "terminal_above", "episodes")
]
"""Cart Pole's end counts (single numbers: no chart)."""


OWN_FINALS = {
    "baird": BAIRD_FINALS,
    "gridworld": tuple(k for k in FINAL_METRICS if k.startswith("slip_")),
    "cartpole": (),
    "mountaincar": (),
    "acrobot": (),
}
"""Single numbers only one env logs: hidden in that env's view alone (a tag holds 20000 chars)."""
TAG_LIMIT = 20000
"""MLflow's longest experiment tag value (mlflow.utils.validation)."""

CLASSIC = ("cartpole", "mountaincar", "acrobot")
CHAR_PX, HEADER_PAD, MODELS_PX = 6.2, 30, 90
"""A header's width: its text at the UI's 12 px font (about 6.2 px a character) plus padding and
the sort icon, so that no header is cut (`header_width`); the Models cell holds an icon and a
link."""


def _col(kind: str, key: str) -> str:
    return f"{kind}.`{key}`"


def columns(env: str) -> list[str]:
    """The comparison's columns in their order: method, seed, regime, goal reached (Grid World),
    final reward, final log10 loss, V_O/V_pT/V_T (classic control), the model; then γ and the
    setting, which a preset holds constant (they come last, so that the comparison fits a
    1366-pixel screen)."""
    cols = [
        _col("params", "method.name"),
        _col("params", "seed"),
        _col("tags", TAG_REGIME),
    ]
    if env not in CLASSIC:
        cols.append(_col("metrics", "final/goal_reached"))
    cols += [_col("metrics", "final/reward"), _col("metrics", "final/log10_loss")]
    if env != "gridworld":
        cols += [_col("metrics", f"eval/{v}") for v in ("V_O", "V_pT", "V_T")]
    return [*cols, _col("attributes", "Models"), *CONSTANT]


CONSTANT = [_col("params", "gamma"), _col("params", "setting.name")]
LEADING = {_col("attributes", "Run Name"): 140, "runDateAndNestInfo": 100, "duration": 70}
"""The table's own first columns (the UI's column ids: name, created, duration) and
their widths in pixels; the comparison's columns follow, each as wide as its header."""


def header_width(column: str) -> int:
    """Pixels for a column's header (the key after its kind: "seed") to read whole."""
    if column == _col("attributes", "Models"):
        return MODELS_PX
    text = column.split(".", 1)[1].strip("`")
    return int(len(text) * CHAR_PX + HEADER_PAD)


def column_state(env: str) -> tuple[list[str], dict[str, int]]:
    """(column order, widths): the comparison right after the run name, each column as wide as
    its header."""
    cols = columns(env)
    widths = {**LEADING, **{c: header_width(c) for c in cols}}
    return [*LEADING, *cols], widths


def _line(key: str, section: str, log: bool = False) -> dict[str, Any]:
    return {
        "uuid": uuid.uuid5(uuid.NAMESPACE_URL, key).hex,
        "type": "LINE",
        "runsCountToCompare": 10,
        "metricSectionId": section,
        "deleted": False,
        "isGenerated": False,
        "metricKey": key,
        "displayName": key.split("/")[-1],
        "lineSmoothness": 0,
        "xAxisScaleType": "linear",
        "scaleType": "log" if log else "linear",
        "range": {},
        "xAxisKey": "step",
        "selectedXAxisMetricKey": "",
        "yAxisKey": "metric",
        "yAxisExpressions": [],
        "ignoreOutliers": False,
        "useGlobalXaxisKey": True,
        "useGlobalLineSmoothing": True,
    }


def _hidden(env: str) -> list[str]:
    """The single numbers of `env` (final/…, time/…): every env's own ones for an env tdrg
    does not know."""
    others = {k for e, own in OWN_FINALS.items() if e != env and env in OWN_FINALS for k in own}
    finals = [k for k in FINAL_METRICS if k not in others]
    keys = [LEGACY_METRICS[k] for k in (*finals, *TIME_METRICS)] + ["final/log10_loss"]
    if env == "cartpole" or env not in OWN_FINALS:
        keys += [f"final/{p}" for p in PROBES]
    return keys


def charts(env: str = "") -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(chart cards, sections): train then eval first, loss on a log axis; the single numbers
    (final/…, time/…) hidden: they are columns of the table, not one-point charts."""
    names = ("train", "eval", "values", "final", "time")
    sections = [
        {
            "uuid": uuid.uuid5(uuid.NAMESPACE_URL, f"section/{n}").hex,
            "name": n,
            "display": n in ("train", "eval", "values"),
            "isReordered": True,  # the UI appends new charts after ours, loss and reward first
            "deleted": False,
        }
        for n in names
    ]
    sid = {s["name"]: s["uuid"] for s in sections}
    cards = [
        _line("train/log10_loss", sid["train"]),  # readable where the log axis prints "0"
        _line("eval/reward", sid["eval"]),
        _line("train/loss", sid["train"], log=True),
    ]
    for key in _hidden(env):
        card = _line(key, sid[key.split("/")[0]])
        cards.append({**card, "type": "BAR", "deleted": True})
    return cards, sections


GROUP_BY = {
    "groupByKeys": [{"mode": "param", "groupByData": "method.name"}],
    "aggregateFunction": "average",
}
"""Runs grouped by method (the UI's `RunsGroupByConfig`): each chart draws a method's mean with
its band, TD against RG; the table's groups open (`groupsExpanded`, one key per method) and
show each group's averages above its runs."""
TRAINING_RUNS = f"tags.`{TAG_COMMIT}` LIKE '%'"
"""The view's search filter: the training runs (a sweep's parent run carries no commit tag and
no results; clear the filter to see it)."""


def view_state(env: str) -> dict[str, Any]:
    """The runs-table view of an experiment of `env`: its training runs and columns, grouped
    and sorted by method."""
    cards, sections = charts(env)
    order, widths = column_state(env)
    return {
        "orderByKey": _col("params", "method.name"),
        "orderByAsc": True,
        "searchFilter": TRAINING_RUNS,
        "startTime": "ALL",
        "lifecycleFilter": "Active",
        "datasetsFilter": [],
        "modelVersionFilter": "All Runs",
        "selectedColumns": columns(env),
        "columnOrder": order,
        "columnWidths": widths,
        "runsHiddenMode": "SHOW_ALL",
        "compareRunCharts": cards,
        "compareRunSections": sections,
        "isAccordionReordered": True,
        "hideEmptyCharts": True,
        "useGroupedValuesInCharts": True,
        "groupBy": GROUP_BY,
        "groupsExpanded": {f"param.method.name.{m}": True for m in METHODS},
        "viewMaximized": False,
        "runListHidden": False,
        "globalLineChartConfig": {"xAxisKey": "step", "lineSmoothness": 0},
    }


def view_tags(env: str) -> dict[str, str]:
    """The experiment tag holding the view (`mlflow.sharedViewState.<VIEW_KEY>`), compact JSON
    within MLflow's TAG_LIMIT: past it the last hidden charts are left out (shown, not lost)."""
    state = view_state(env)
    text = json.dumps(state, separators=(",", ":"))
    while len(text) > TAG_LIMIT and state["compareRunCharts"][-1].get("deleted"):
        state["compareRunCharts"].pop()
        text = json.dumps(state, separators=(",", ":"))
    return {TAG_VIEW + VIEW_KEY: text}


DESCRIPTION = """tdrg runs on {env}: TD vs residual-gradient (RG) training of a deep Q-network \
(Yin, Luo, Liu & Xu 2022). One run is one method and seed; the table shows its final reward and \
log10 Bellman loss.

- **regime** (tag `tdrg.regime`): `good` or `bad`, the paper's reading of the final state values \
(docs/regimes.md).
- **V_O / V_pT / V_T**: mean value over the dataset's ordinary states, the states whose greedy \
action leads to a terminal state, and the terminal states.
- Metrics: `train/…` (loss, lr), `eval/…` (greedy reward, value sets), `values/…` (Grid World \
cells), `final/…` and `time/…` (single numbers, in the table).
"""


REPORT_DESCRIPTION = """tdrg reports: one run per report built by `python -m tdrg.report` over \
this store (its filters and the runs it read as params and `runs_read.json`). Open a run's \
artifacts for `index.html` (the verdict of every claim of the paper, with figures) and \
`verdicts.json`; the metrics `n_<verdict>` count its rows.
"""
STUDIES_DESCRIPTION = """tdrg confirmatory studies: one run per study declared with \
`python -m tdrg.report --declare NAME`, written before any of its runs. Its `plan.json` holds \
the claims that will judge it, the code version, scale, seeds and trials; its runs carry the \
tag `tdrg.study` = NAME (docs/experiments.md).
"""


def description(env: str) -> str:
    """The experiment's description (Markdown, the UI's `mlflow.note.content`)."""
    return DESCRIPTION.format(env=env)
