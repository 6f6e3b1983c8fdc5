"""What a run *is*: the hash of the config that defines its numbers, and the code version.

The code version is a content hash of the modules that compute a run's numbers, read from the
installed files themselves (a checkout, a wheel or an sdist; git is not needed). Each module
counts as its syntax tree without docstrings or comments, so a docs-only commit, a README or
docstring edit or a reformat leaves it unchanged, and any change to what the code computes
changes it. Configs count through the config hash: every value that defines the numbers is in
the resolved config. The git commit is recorded beside both, as information only.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent

NUMBERS = (
    "config.py",
    "envs",
    "data",
    "training",
    "evaluation",
    "run/registry.py",
    "run/torch_setup.py",
)
"""The modules (files, or folders of them) whose code defines a run's numbers. Tracking, the
report, progress, signals, checkpoint files and where a warm start's weights are read from
(run/warm_start.py; copying them in is training/qnet.py's) do not: changing them trains nothing
anew."""

NOT_NUMBERS = (
    "tracking.",
    "checkpoint.",
    "train.progress",
    "resume",
    "experiment.",
    "data.cache_dir",
)
"""Config keys that do not change a run's numbers: where it is logged and resumed, progress,
and the preset's bookkeeping (trial counts, seed base, notes, reasons). The preset's name and
the seed base are identity tags of their own."""


def _canonical(source: str) -> str:
    """The module's code with docstrings and comments gone, in one layout (ast.unparse)."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if not isinstance(body, list) or not body:
            continue
        first = body[0]
        if (
            isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and isinstance(first, ast.Expr)
            and isinstance(first.value, ast.Constant)
            and isinstance(first.value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return ast.unparse(tree)


def _files(root: Path) -> list[Path]:
    out: list[Path] = []
    for part in NUMBERS:
        p = root / part
        out += sorted(p.rglob("*.py")) if p.is_dir() else [p] if p.exists() else []
    return out


def code_version_of(root: Path) -> str:
    """The code version of the tdrg package at `root` (16 hex digits)."""
    h = hashlib.sha256()
    for f in _files(root):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(_canonical(f.read_text(encoding="utf-8")).encode() + b"\0")
    return h.hexdigest()[:16]


def _memo_dir() -> Path:
    return Path(os.environ.get("TDRG_CACHE_DIR", "~/.cache/tdrg")).expanduser()


@functools.cache
def code_version() -> str:
    """The code version of this installed tdrg, once per process. Parsing the modules takes a
    few tenths of a second, so the result is memoised under the hash of their raw bytes in the
    cache folder (`TDRG_CACHE_DIR`, default ~/.cache/tdrg); an unwritable folder only costs the
    parse."""
    raw = hashlib.sha256()
    for f in _files(PACKAGE):
        raw.update(f.relative_to(PACKAGE).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    memo = _memo_dir() / f"code-version-v1-{raw.hexdigest()[:24]}"  # v1: `_canonical`
    with contextlib.suppress(OSError, UnicodeDecodeError):
        known = memo.read_text().strip()
        if len(known) == 16:
            return known
    version = code_version_of(PACKAGE)
    with contextlib.suppress(OSError):
        memo.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=memo.parent, prefix=memo.name, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(version)
        os.replace(tmp, memo)
    return version


def numbers_config(flat: dict[str, str]) -> dict[str, str]:
    """The flattened config less NOT_NUMBERS: what the config hash covers."""
    return {k: v for k, v in flat.items() if not k.startswith(NOT_NUMBERS)}


def config_hash(flat: dict[str, str]) -> str:
    """The hash of a run's numbers-defining config (16 hex digits)."""
    blob = json.dumps(numbers_config(flat), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def run_key(
    flat: dict[str, str], code: str, place: str = "1/1", experiment: str = "", stage: str = ""
) -> str:
    """A run's key: its config hash, code version, place in a stack, preset and stage.

    Two commands for one key mean the same run; anything else is another run."""
    blob = json.dumps(
        {
            "config": config_hash(flat),
            "code": code,
            "place": place,
            "experiment": experiment,
            "stage": stage,
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]
