"""index.html: verdicts, statistics, figures (relative PNGs), left-out runs. No external assets."""

from __future__ import annotations

import html

CSS = "\n".join(
    [
        "body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;"
        "margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}",
        "h1{font-size:1.6em;margin-bottom:.2em}",
        "h2{margin-top:1.6em;border-bottom:1px solid #ddd}",
        "table{border-collapse:collapse;width:100%;font-size:.85em}",
        "th,td{border:1px solid #ddd;padding:4px 6px;vertical-align:top;text-align:left}",
        "th{background:#f4f4f4;position:sticky;top:0}",
        ".reproduced{background:#d8f3dc}",
        ".contradicted{background:#ffd6d6}",
        ".inconclusive{background:#fff3c4}",
        ".notrun{background:#eee;color:#666}",
        ".v{font-weight:600;white-space:nowrap}",
        "figure{margin:1em 0}",
        "img{max-width:100%;border:1px solid #eee}",
        "figcaption{font-size:.85em;color:#444}",
        "code{background:#f4f4f4;padding:0 3px}",
        ".meta{color:#555;font-size:.9em}",
        ".summary span{margin-right:1em}",
    ]
)


def _cls(v: str) -> str:
    return v.replace(" ", "")


def page(meta: dict, verdicts, figures: list[tuple[str, str, str]], left_out) -> str:
    e = html.escape
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v.verdict] = counts.get(v.verdict, 0) + 1
    out = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width,initial-scale=1'>",
        f"<title>tdrg report</title><style>{CSS}</style></head><body>",
        "<h1>TD vs RG: the paper's claims, checked against our runs</h1>",
        f"<p class='meta'>Store <code>{e(meta['uri'])}</code> · filters {e(meta['filters'])} · "
        f"{meta['n_finished']} finished runs used, {len(left_out)} left out · groups: "
        f"{e(', '.join(meta['groups']) or 'none')} · bootstrap seed {meta['seed']}, "
        f"{meta['n_resamples']} resamples · 95% intervals throughout.</p>",
        "<p class='summary'>"
        + "".join(
            f"<span class='{_cls(k)} v'>{e(k)}: {n}</span>" for k, n in sorted(counts.items())
        )
        + "</p>",
        "<h2 id='verdicts'>Verdicts</h2>",
        "<p class='meta'>One row per claim of <code>tdrg/conf/claims.yaml</code> and group of runs "
        "(scale · commit; no statistic mixes groups). Quick-scale rows judge quick-scale runs "
        "against the paper's numbers. Rules: docs/report.md.</p>",
        "<table id='verdict-table'><thead><tr><th>figure</th><th>claim</th><th>runs</th>"
        "<th>verdict</th><th>ours</th><th>paper</th></tr></thead><tbody>",
    ]
    for v in verdicts:
        c = v.claim
        out.append(
            f"<tr class='{_cls(v.verdict)}'><td>{e(c.figure)}</td><td><b>{e(c.id)}</b><br>"
            f"{e(c.text)}</td><td>{e(v.group)}</td><td class='v'>{e(v.verdict)}</td>"
            f"<td>{e(v.ours)}</td><td>{e(v.paper)}</td></tr>"
        )
    out.append("</tbody></table><h2 id='figures'>Figures</h2>")
    for name, png, cap in figures:
        out.append(
            f"<figure id='{e(name)}'><img src='{e(png)}' alt='{e(name)}'>"
            f"<figcaption><b>{e(name)}.</b> {e(cap)}</figcaption></figure>"
        )
    out.append("<h2 id='left-out'>Runs left out (not FINISHED, or repeated)</h2>")
    if left_out:
        out.append(
            "<table><thead><tr><th>run</th><th>experiment</th><th>status</th>"
            "<th>tdrg.status_reason</th></tr></thead><tbody>"
        )
        for r in left_out:
            out.append("<tr>" + "".join(f"<td>{e(str(x))}</td>" for x in r) + "</tr>")
        out.append("</tbody></table>")
    else:
        out.append("<p>None.</p>")
    out.append("</body></html>")
    return "\n".join(out)
