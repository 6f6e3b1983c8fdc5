"""The layers contract: every import in tdrg/ (module level, inside functions, relative ones,
under TYPE_CHECKING too) points down the layer order or stays in its layer, and none closes a
cycle. `python tests/test_layers.py PATH/TO/tdrg` prints what a tree breaks (exit 1 if any)."""

from __future__ import annotations

import ast
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "tdrg"

LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("config", ("tdrg.config", "tdrg.identity", "tdrg.catalog", "tdrg.handover")),
    ("envs", ("tdrg.envs",)),
    ("data", ("tdrg.data",)),
    ("training", ("tdrg.training",)),
    ("evaluation", ("tdrg.evaluation",)),
    ("tracking", ("tdrg.tracking",)),
    ("run", ("tdrg.run", "tdrg.train", "tdrg.paper")),
    ("report", ("tdrg.report", "tdrg.summary", "tdrg.register")),
]
"""Top to bottom: a module may import its own layer and those above it, never one below."""
FREE = ("tdrg",)
"""The package root (its version string): importable from anywhere, imports nothing."""


def modules(root: Path) -> dict[str, Path]:
    """Dotted name -> file of every module of the package at `root`."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        parts = list(f.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The package's modules that module `name` imports anywhere in its file."""
    out: set[str] = set()
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = name.split(".") if is_pkg else name.split(".")[:-1]
                here = here[: len(here) - (node.level - 1)]
                base = ".".join(here + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:  # `import tdrg.a.b` names tdrg.a.b; an attribute its module
                t = t.rpartition(".")[0]
            if t and t != name and not name.startswith(t + "."):
                out.add(t)
    return out


def layer_of(name: str) -> int | None:
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            return i
    return None


def reachable(edges: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = [start]
    while todo:
        for w in edges[todo.pop()]:
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Groups of modules that reach each other through imports (more than one module each)."""
    reach = {v: reachable(edges, v) for v in edges}
    groups = {
        frozenset([v, *(w for w in reach[v] if v in reach[w])]) for v in edges if v in reach[v]
    }
    return sorted(sorted(g) for g in groups if len(g) > 1)


def problems(root: Path) -> list[str]:
    """Every module without a layer, every upward import, every cycle of the tree at `root`."""
    known = modules(root)
    edges = {m: imports(m, f, known) for m, f in known.items()}
    out = []
    for m in sorted(known):
        if m not in FREE and layer_of(m) is None:
            out.append(f"{m}: in no declared layer")
    for m, targets in sorted(edges.items()):
        lm = 0 if m in FREE else layer_of(m)
        for t in sorted(targets):
            lt = layer_of(t)
            if lm is not None and lt is not None and lt > lm:
                out.append(f"{m} ({LAYERS[lm][0]}) imports {t} ({LAYERS[lt][0]}): upward")
            if m in FREE and t not in FREE:
                out.append(f"{m} imports {t}: the package root imports nothing")
    out += [f"cycle of {len(c)}: {', '.join(c)}" for c in cycles(edges)]
    return out


def test_tdrg_keeps_its_layers() -> None:
    assert problems(ROOT) == []


READERS = ("tdrg.report", "tdrg.summary")
"""What reads a store: it reads the store alone, never the training side's code."""
NOT_FOR_READERS = ("tdrg.run", "tdrg.training", "tdrg.train", "tdrg.paper")


def test_the_report_reads_the_store_alone() -> None:
    """`tdrg.report` and `tdrg.summary` reach nothing of run/ or training/, statically (lazy
    imports included): runs are matched to presets from their tags and conf/presets.json."""
    known = modules(ROOT)
    edges = {m: imports(m, f, known) for m, f in known.items()}
    for start in (m for m in known if m.startswith(READERS)):
        reached = sorted(t for t in reachable(edges, start) if t.startswith(NOT_FOR_READERS))
        assert reached == [], f"{start} reaches {reached}"


def test_every_layer_has_modules() -> None:
    names = modules(ROOT)
    for i, (layer, _) in enumerate(LAYERS):
        assert any(layer_of(m) == i for m in names), layer


@pytest.mark.parametrize(
    ("module", "line", "expected"),
    [
        ("envs/base.py", "from tdrg.data.transitions import Transitions", "upward"),
        ("training/loop.py", "from tdrg.run import signals", "upward"),
        ("tracking/names.py", "from . import runs", "cycle of"),
        ("tracking/names.py", "from .runs import open_store", "cycle of"),
        ("config.py", "import tdrg.run.registry", "upward"),
    ],
)
def test_an_added_upward_import_or_cycle_fails(
    tmp_path: Path, module: str, line: str, expected: str
) -> None:
    """The check can fail: one import added inside a function of a copy of the package."""
    copy = tmp_path / "tdrg"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__", "conf"))
    f = copy / module
    f.write_text(f.read_text() + f"\n\ndef _added() -> None:\n    {line}  # noqa\n")
    found = problems(copy)
    assert any(expected in p for p in found), found


if __name__ == "__main__":
    found = problems(Path(sys.argv[1] if len(sys.argv) > 1 else ROOT).resolve())
    print("\n".join(found) or "no layer problems")
    raise SystemExit(1 if found else 0)
