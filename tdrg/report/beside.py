"""`python -m tdrg.report.beside docs/results/A docs/results/B`: two studies' verdicts of the
claims they share, side by side (Markdown), e.g. each Grid World claim at quick scale (`qc-2`)
beside the paper's own scale (`gw-paper-1`).

A row is a claim both plans judged, in the order of the second study's verdicts; each cell is
the verdict and our number as that study's `verdicts.json` wrote them (a claim judged in several
groups of one study gets one line per group). A claim only one study judged is left out.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tdrg.report.query import ReportError


def _rows(folder: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    try:
        plan = json.loads((folder / "plan.json").read_text())
        rows = json.loads((folder / "verdicts.json").read_text())
    except (OSError, ValueError) as e:
        raise ReportError(f"{folder}: not an exported study ({e})") from e
    return plan, rows


def _cell(rows: list[dict[str, Any]]) -> str:
    text = "<br>".join(f"**{r['verdict']}**: {r['ours']}" for r in rows)
    return text.replace("|", "\\|")


def table(a: Path, b: Path) -> str:
    """The Markdown table of the claims both studies judged."""
    (pa, ra), (pb, rb) = _rows(a), _rows(b)
    by_a: dict[str, list[dict[str, Any]]] = {}
    for r in ra:
        by_a.setdefault(r["claim"], []).append(r)
    head = [
        f"| claim | {pa['study']} ({pa['scale']} scale) | {pb['study']} ({pb['scale']} scale) |",
        "| --- | --- | --- |",
    ]
    seen, lines = set(), []
    for r in rb:
        c = r["claim"]
        if c in seen or c not in by_a:
            continue
        seen.add(c)
        mine = [x for x in rb if x["claim"] == c]
        lines.append(f"| `{c}` | {_cell(by_a[c])} | {_cell(mine)} |")
    if not lines:
        raise ReportError(f"{pa['study']} and {pb['study']} judged no claim in common")
    return "\n".join(head + lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tdrg.report.beside", description=__doc__)
    p.add_argument("first", type=Path, help="a study folder (docs/results/NAME)")
    p.add_argument("second", type=Path, help="another, whose claims set the rows")
    p.add_argument("--out", type=Path, help="write the table here (default: print it)")
    a = p.parse_args(argv)
    try:
        text = table(a.first, a.second)
    except ReportError as e:
        print(f"tdrg.report.beside: {e}", file=sys.stderr)
        return 1
    if a.out:
        a.out.write_text(text)
        print(f"{a.out}: {text.count(chr(10)) - 2} claims of {a.first.name} beside {a.second.name}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
