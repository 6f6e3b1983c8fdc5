"""index.html: verdicts (judged, then not run), groups, figures, left-out runs. No external
assets: the per-run strips beside value claims are inline SVG, the figures data URIs
(`inline_images`), so the page renders inside MLflow's artifact viewer too."""

from __future__ import annotations

import base64
import html
import math
import re
from pathlib import Path

from tdrg.report import claims as claims_mod
from tdrg.report import stats
from tdrg.report.verdicts import tally
from tdrg.tracking.names import TAG_COMPUTE, column

CSS = "\n".join(
    [
        "body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1280px;"
        "margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}",
        "h1{font-size:1.6em;margin-bottom:.2em}",
        "h2{margin-top:1.6em;border-bottom:1px solid #ddd}",
        "table{border-collapse:collapse;width:100%;font-size:.85em}",
        "th,td{border:1px solid #ddd;padding:4px 6px;vertical-align:top;text-align:left}",
        "th{background:#f4f4f4;position:sticky;top:0}",
        ".reproduced{background:#d8f3dc}",
        ".contradicted{background:#ffd6d6}",
        ".inconclusive{background:#fff3c4}",
        ".calibrated{background:#e6e6e6}",
        ".headline{font-size:1.1em}",
        ".notrun{background:#eee;color:#666}",
        ".v{font-weight:600;white-space:nowrap}",
        ".why{color:#6a4b00}",
        ".err{color:#b00020;font-weight:600}",
        ".ex{color:#555}",
        "figure{margin:1em 0}",
        "img{max-width:100%;border:1px solid #eee}",
        "figcaption{font-size:.85em;color:#444}",
        "code{background:#f4f4f4;padding:0 3px}",
        ".meta{color:#555;font-size:.9em}",
        ".summary span{margin-right:1em}",
        ".rid{user-select:all;font-size:.8em;color:#555}",
        "table.verdicts{table-layout:fixed}",
        "table.verdicts td{overflow-wrap:anywhere}",
    ]
)


def _cls(v: str) -> str:
    return v.replace(" ", "")


def strip(values: list[float], band: tuple[float, float], target: float) -> str:
    """A small inline SVG: the runs' values (dots), the claim's band (green) and the paper's
    value (a black tick), on one axis."""
    if not values:
        return ""
    lo = min([*values, band[0], target])
    hi = max([*values, band[1], target])
    span = hi - lo or 1.0
    w, h, pad = 180, 22, 6

    def x(v: float) -> float:
        return pad + (v - lo) / span * (w - 2 * pad)

    parts = [
        f"<svg class='strip' width='{w}' height='{h}' viewBox='0 0 {w} {h}' role='img' "
        f"aria-label='runs, band and paper value'>",
        f"<rect x='{x(band[0]):.1f}' y='4' width='{max(x(band[1]) - x(band[0]), 1):.1f}' "
        "height='14' fill='#b7e4c7'/>",
        f"<line x1='{pad}' x2='{w - pad}' y1='11' y2='11' stroke='#999' stroke-width='0.5'/>",
        f"<line x1='{x(target):.1f}' x2='{x(target):.1f}' y1='2' y2='20' stroke='#000' "
        "stroke-width='1.5'/>",
    ]
    parts += [
        f"<circle cx='{x(v):.1f}' cy='11' r='2.5' fill='#d62728' fill-opacity='0.7'/>"
        for v in values
        if math.isfinite(v)
    ]
    parts.append("</svg>")
    return "".join(parts)


def _row(v, e, runs=None, ui: str = "") -> str:
    c = v.claim
    ours = e(v.ours)
    if v.values and v.band is not None and v.target is not None:
        ours += "<br>" + strip(v.values, v.band, v.target)
    notes = []
    if v.reason:
        notes.append(f"<div class='why'>why: {e(v.reason)}</div>")
    if v.needs:
        notes.append(f"<div class='why'>{e(v.needs)}</div>")
    if v.excluded:
        notes.append(f"<div class='ex'>excluded: {e(v.excluded)}</div>")
    if v.error:
        notes.append(f"<div class='err'>error: {e(v.error)}</div>")
    holm = (
        f"<br><span class='ex'>Holm p for {v.p_holm_rep:.3g}, against {v.p_holm:.3g}</span>"
        if math.isfinite(v.p_holm)
        else ""
    )
    return (
        f"<tr class='{_cls(v.verdict)}'><td>{e(c.figure)}</td><td><b>{e(c.id)}</b> "
        f"<span class='ex'>({e(c.kind)})</span><br>{e(claims_mod.shown(c))}</td>"
        f"<td>{_group_link(v, e)}{_verdict_runs(runs, e, ui)}</td>"
        f"<td class='v'>{e(v.verdict)}{holm}</td><td>{ours}{''.join(notes)}</td>"
        f"<td>{e(v.paper)}</td></tr>"
    )


def _verdict_runs(runs, e, ui: str = "") -> str:
    """The runs behind a verdict row, each linked to its MLflow page (folded: '14 runs')."""
    line = _runs_line(runs, e, ui)
    if not line:
        return ""
    return f"<details><summary>{len(runs)} runs</summary>{line}</details>"


def _group_link(v, e) -> str:
    """The verdict's group, linked to its section (which links each of its runs); a
    conjunction's row has no group section, so no link."""
    key = getattr(v, "group_key", "")
    if not key or key.startswith("conj:"):
        return e(v.group)
    return f"<a href='#g-{e(key)}'>{e(v.group)}</a>"


UI_URL = "http://127.0.0.1:5000"
"""The tracking UI a report's run links point at by default (`make ui`'s address)."""


def run_link(experiment_id: str, run_id: str, ui: str = UI_URL) -> str:
    """A run's page in the MLflow UI at `ui`, absolute (a report opened as a file, or in
    another tab, lands on it) and in model-training mode."""
    base = ui.rstrip("/")
    return f"{base}/#/experiments/{experiment_id}/runs/{run_id}?workflowType=machine_learning"


ANCHORS = """<script>
document.addEventListener('click', function (ev) {
  var a = ev.target.closest('a[href^="#"]');
  if (!a) return;
  var t = document.getElementById(decodeURIComponent(a.getAttribute('href').slice(1)));
  if (t) { ev.preventDefault(); t.scrollIntoView(); }
});
</script>"""
"""In-page links that scroll by script: inside MLflow's artifact viewer the page is a blob: in
a frame sandboxed with allow-scripts only, where following `#id` is refused as a local
resource and no link may navigate the top window or open one; scripts may still scroll."""


def compute_kinds(runs) -> list[str]:
    """The compute kinds (`tdrg.compute`) a group's runs trained on, a resumed run's each."""
    col = column(TAG_COMPUTE)
    if col not in runs:
        return []
    kinds = {k for v in runs[col].dropna() for k in str(v).split(" → ") if k}
    return sorted(kinds)


def _compute_note(runs, e) -> str:
    kinds = compute_kinds(runs)
    if len(kinds) > 1:
        return (
            f" · <b>mixes compute kinds</b> ({e('; '.join(kinds))}): its runs are not bitwise "
            "those one kind would give"
        )
    return f" · trained on {e(kinds[0])}" if kinds else ""


def _runs_line(runs, e, ui: str = "") -> str:
    """The group's runs, each linked to its MLflow page (a new tab) with its run id as text to
    copy (inside MLflow's sandboxed viewer no link can leave the frame)."""
    if runs is None or "run_id" not in runs:
        return ""
    links = []
    for _, r in runs.iterrows():
        rid = str(r["run_id"])
        name = r.get("tags.mlflow.runName") or rid[:8]
        href = run_link(str(r.get("experiment_id", "")), rid, ui or UI_URL)
        links.append(
            f"<a target='_blank' rel='noopener' href='{e(href)}'>{e(str(name))}</a> "
            f"<code class='rid'>{e(rid)}</code>"
        )
    return f"<p class='meta runs'>runs: {', '.join(links)}</p>"


def inline_images(page_html: str, folder: Path) -> str:
    """Every `<img src='x.png'>` of the page as a data URI, so the page renders wherever it
    is opened (inside MLflow's sandboxed artifact viewer, or copied alone)."""

    def data(m: re.Match) -> str:
        path = folder / html.unescape(m.group(2))
        if not path.is_file():
            return m.group(0)
        b64 = base64.b64encode(path.read_bytes()).decode()
        return f"{m.group(1)}data:image/png;base64,{b64}{m.group(3)}"

    return IMG.sub(data, page_html)


IMG = re.compile(r"(<img src=')([^':]+\.png)(')")

HEAD = (
    "<table class='verdicts' {id}><thead><tr><th>figure</th><th>claim</th><th>group</th>"
    "<th>verdict</th><th>ours</th><th>paper</th></tr></thead><tbody>"
)


def page(
    meta: dict,
    verdicts,
    figures: list[tuple[str, str, str]],
    left_out,
    groups=(),
    families: dict | None = None,
    summaries: dict | None = None,
    group_figs: dict | None = None,
) -> str:
    """The whole page: header and verdict counts, judged rows, groups, figures, claims not
    run, runs left out."""
    e = html.escape
    judged = [v for v in verdicts if v.verdict != stats.NOT_RUN]
    not_run = [v for v in verdicts if v.verdict == stats.NOT_RUN]
    out = _head(meta, verdicts, left_out, groups, sum((families or {}).values()))
    out[-1:-1] = headline(judged)
    glance = at_a_glance(judged)
    if glance:  # before the full table's heading
        at = next(i for i, x in enumerate(out) if x.startswith("<h2 id='verdicts'>"))
        out[at:at] = glance
    runs_of = {g.key: g.runs for g in groups}
    for name in sections(judged):
        rows = [v for v in judged if v.study == name]
        title = f"confirmatory study {name}" if name else "exploratory groups"
        out.append(f"<tr class='section'><th colspan='6'>{e(title)}: {len(rows)} rows</th></tr>")
        ui = meta.get("ui", UI_URL)
        out += [_row(v, e, runs_of.get(getattr(v, "group_key", "")), ui) for v in rows]
    out.append("</tbody></table>")
    out += _groups(groups, families or {}, summaries or {}, group_figs or {}, meta.get("ui", ""))
    out.append("<h2 id='figures'>Figures</h2>")
    for name, png, cap in figures:
        out.append(
            f"<figure id='{e(name)}'><img src='{e(png)}' alt='{e(name)}'>"
            f"<figcaption><b>{e(name)}.</b> {e(cap)}</figcaption></figure>"
        )
    out += _not_run(not_run)
    out += _left_out(left_out)
    out.append(ANCHORS)
    out.append("</body></html>")
    page = "\n".join(out)
    return page.replace(CONTENTS, contents(page), 1)


def sections(judged) -> list[str]:
    """The verdict table's sections: each confirmatory study (by name), then "" (exploratory)."""
    studies = sorted({v.study for v in judged if v.study})
    return [*studies, ""] if any(not v.study for v in judged) else studies


def headline(judged) -> list[str]:
    """The page's answer first: each confirmatory study's tally, judged as its plan said, then
    the exploratory groups' tally apart (never added to a study's)."""
    e = html.escape
    out = []
    for name in sections(judged):
        rows = [v for v in judged if v.study == name]
        what = (
            f"Confirmatory study <b>{e(name)}</b> (declared before its runs, judged by its plan's "
            "claims, its own Holm family)"
            if name
            else "Exploratory groups (any other runs: not a study; their own Holm family)"
        )
        out.append(f"<p class='headline'>{what}: {split_tally(rows)}</p>")
    return out


def split_tally(rows) -> str:
    """The rows' verdict counts, the paper's claims (figures F*) and the claims beyond it (B*)
    apart: a textbook counterpoint's verdict is never added to the paper's."""
    e = html.escape

    def spans(vs) -> str:
        return "".join(
            f"<span class='{_cls(k)} v'>{e(k)}: {n}</span>" for k, n in tally(vs).items()
        )

    paper = [v for v in rows if not v.claim.figure.startswith("B")]
    beyond = [v for v in rows if v.claim.figure.startswith("B")]
    parts = [f"the paper's claims {spans(paper)}"] if paper else []
    parts += [f"beyond the paper {spans(beyond)}"] if beyond else []
    return " · ".join(parts)


MAIN_CLAIMS = (
    "central_thesis_gridworld",
    "central_thesis_cartpole",
    "td_more_reward_gridworld",
    "td_more_reward_cartpole",
    "td_more_reward_mountaincar",
    "td_more_reward_acrobot",
    "rg_bad_count_gridworld",
    "td_bad_count_gridworld",
    "rg_more_bad_gridworld",
    "rg_more_bad_cartpole",
    "td_good_regime_cartpole",
)
"""The paper's main claims, in the order the page's first table gives them: the thesis per
environment, TD ahead per environment, the Grid World counts, the Cart Pole regimes."""


def at_a_glance(judged) -> list[str]:
    """The answer first: one compact row per main claim and group (a study's first), with
    verdict, our number, the paper's and the scale; the full table follows."""
    e = html.escape
    rows = [v for i in MAIN_CLAIMS for v in judged if v.claim.id == i]
    rows.sort(key=lambda v: (MAIN_CLAIMS.index(v.claim.id), v.study == ""))
    if not rows:
        return []
    out = [
        "<h2 id='glance'>At a glance: the paper's main claims</h2>",
        "<table class='glance'><thead><tr><th>claim</th><th>where</th><th>verdict</th>"
        "<th>ours</th><th>paper</th></tr></thead><tbody>",
    ]
    for v in rows:
        where = f"study {v.study}" if v.study else "exploratory"
        out.append(
            f"<tr class='{_cls(v.verdict)}'><td><b>{e(v.claim.id)}</b></td>"
            f"<td>{e(where)} · {e(v.scale)} scale</td><td class='v'>{e(v.verdict)}</td>"
            f"<td>{e(v.ours)}</td><td>{e(v.paper)}</td></tr>"
        )
    out.append("</tbody></table>")
    return out


def family_line(m: int) -> str:
    """The page's sentence on the report's Holm families, m tests in all."""
    return (
        f"Families: Holm's correction within each confirmatory study and within the exploratory "
        f"groups, {m} tests in all (each judged row's test for the claim and its test against "
        "it), so in each family P(any false verdict, reproduced or contradicted) ≤ 0.05 "
        "whatever the dependence between tests; expected false verdicts if no claim held: at "
        f"most about 0.05 per family (uncorrected, up to {0.05 * m:.2f})."
    )


CONTENTS = "<!-- contents -->"
SECTIONS = (
    ("glance", "at a glance"),
    ("verdicts", "verdicts"),
    ("groups", "groups"),
    ("figures", "figures"),
    ("not-run", "not run"),
    ("left-out", "runs left out"),
)


def contents(page: str) -> str:
    """In-page links to the sections the page has (they scroll by script inside MLflow's
    viewer: ANCHORS)."""
    links = [f"<a href='#{i}'>{t}</a>" for i, t in SECTIONS if f"<h2 id='{i}'>" in page]
    return f"<p class='meta'>Contents: {' · '.join(links)}</p>"


def _head(meta: dict, rows, left_out, groups, m: int = 0) -> list[str]:
    """From the doctype to the verdict table's header: store, filters, counts, the rules."""
    e = html.escape
    return [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width,initial-scale=1'>",
        f"<title>tdrg report</title><style>{CSS}</style></head><body>",
        "<h1>TD vs RG: the paper's claims, checked against our runs</h1>",
        f"<p class='meta'>Store <code>{e(meta['uri'])}</code> · filters {e(meta['filters'])} · "
        f"{meta['n_counted']} runs counted ({meta['n_diverged']} diverged), {len(left_out)} "
        f"left out · {len(groups)} groups · Monte Carlo seed {meta['seed']} · every test at 5 %."
        "</p>",
        f"<p class='summary'>{split_tally(rows)}</p>",
        CONTENTS,
        "<h2 id='verdicts'>Verdicts</h2>",
        "<p class='meta'>One row per claim of <code>tdrg/conf/claims.yaml</code> and group of runs "
        "whose config is the claim's experiment (one code version, one config; no statistic "
        "mixes groups). Reproduced and contradicted each need a test at 5 % after Holm. "
        "Every claim is judged at every scale it has runs of; the row's group names its scale "
        "(only paper scale trains at the paper's budget). A claim the group's scale was tuned "
        "on reads calibrated, with what its test would say. Rules: docs/report.md. Value "
        "strips: runs (red), band (green), the paper's value (black).</p>",
        f"<p class='meta family'>{e(family_line(m))}</p>",
        HEAD.format(id="id='verdict-table'"),
    ]


def _groups(groups, families: dict, summaries: dict, group_figs: dict, ui: str = "") -> list[str]:
    """The groups section: per group its key, family size, summary lines and figures."""
    e = html.escape
    out = [
        "<h2 id='groups'>Groups</h2>",
        "<p class='meta'>A group: env, setting, γ, scale, the full code version (+dirty "
        "included), the stage, and every numbers-defining param (docs/report.md). Tests: how "
        "many of its Holm family (its study's, or the exploratory groups') are this group's.</p>",
    ]
    for g in groups:
        m = families.get(g.key, 0)
        out.append(
            f"<h3 id='g-{e(g.key)}'>{e(g.label)}</h3><p class='meta'>key <code>{e(g.key)}</code>"
            f" · {len(g.runs)} runs · {m} tests in its Holm family"
            f"{_compute_note(g.runs, e)}</p>"
        )
        out.append(_runs_line(g.runs, e, ui))
        lines = summaries.get(g.key, [])
        if lines:
            out.append("<table><tbody>")
            out += [f"<tr><td>{e(a)}</td><td>{e(b)}</td></tr>" for a, b in lines]
            out.append("</tbody></table>")
        for png, cap in group_figs.get(g.key, []):
            out.append(
                f"<figure><img src='{e(png)}' alt='{e(png)}'><figcaption>{e(cap)}</figcaption>"
                "</figure>"
            )
    return out


def _not_run(not_run) -> list[str]:
    """The claims without runs of their config, in the verdict table's columns."""
    out = ["<h2 id='not-run'>Not run</h2>"]
    if not not_run:
        return [*out, "<p>None: every claim has runs of its config.</p>"]
    out.append(HEAD.format(id="id='not-run-table'"))
    out += [_row(v, html.escape) for v in not_run]
    out.append("</tbody></table>")
    return out


def _left_out(left_out) -> list[str]:
    """The runs not counted (not FINISHED and not diverged, or repeated), with their reason."""
    out = ["<h2 id='left-out'>Runs left out (not FINISHED and not diverged, or repeated)</h2>"]
    if not left_out:
        return [*out, "<p>None.</p>"]
    out.append(
        "<table><thead><tr><th>run</th><th>experiment</th><th>status</th>"
        "<th>tdrg.status_reason</th></tr></thead><tbody>"
    )
    for r in left_out:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>")
    out.append("</tbody></table>")
    return out
