"""Grid World map with the state values as a heat map and the greedy policy as arrows: the
one painter of the map (`draw_map`), for per-run pictures and the report."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize, to_rgb
from matplotlib.figure import Figure

from tdrg.envs.gridworld import ARROWS, GridWorld, Layout, parse_layout

CMAP = "viridis"


def _text_colour(rgba: tuple[float, float, float, float]) -> str:
    """Black on light cells, white on dark ones."""
    r, g, b, _ = rgba
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


KIND_COLOURS = {"S": "#9ecae1", "T": "#fc9272", "G": "#a1d99b", ".": "#f7f7f7"}
"""Cell colours of a map drawn without values: start, trap, goal, free."""


def policy_values_figure(
    world: GridWorld, values: np.ndarray, greedy: np.ndarray, title: str = ""
) -> Figure:
    """The map coloured by V per cell (numbers written in), arrows of the greedy action.

    `values` and `greedy` have one entry per cell (row-major); terminal cells show T (trap) or
    G (goal) and their value, the start cell an S beside its arrow.
    """
    lay = world.layout
    # fixed axes, not a layout engine: constrained layout doubles the drawing time
    fig = Figure(figsize=(1.2 * lay.width + 1.6, 1.2 * lay.height + 0.8))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.78, 0.86))
    cax = fig.add_axes((0.84, 0.08, 0.025, 0.78))
    im = draw_map(ax, lay, values, greedy)
    fig.colorbar(im, cax=cax, label="V(s) = max Q(s, ·)")
    if title:
        ax.set_title(title)
    return fig


def draw_map(
    ax: Any,
    layout: Layout | Sequence[str],
    values: np.ndarray | None = None,
    greedy: np.ndarray | None = None,
    title: str = "",
) -> Any:
    """Paint a Grid World map on `ax`: with `values` (one per cell, row-major) as a heat map
    with each value written in, else each cell coloured by its kind; T and G on terminal
    cells, the `greedy` action's arrow on the others, S at the start. Returns the image
    (for a colorbar). The one painter of the map: per-run pictures and the report use it."""
    lay = layout if isinstance(layout, Layout) else parse_layout(layout)
    if values is None:
        kinds = np.array([[to_rgb(KIND_COLOURS[c]) for c in row] for row in lay.rows])
        im = ax.imshow(kinds)
        colours = {cell: "black" for cell in lay.cells}
        v = None
    else:
        v = np.asarray(values, dtype=np.float64).reshape(lay.height, lay.width)
        norm = Normalize(vmin=float(v.min()), vmax=float(v.max()) if v.max() > v.min() else None)
        im = ax.imshow(v, cmap=CMAP, norm=norm)
        cmap = im.get_cmap()
        colours = {c: _text_colour(cmap(norm(v[lay.coords(c)]))) for c in lay.cells}
    a = None if greedy is None else np.asarray(greedy).reshape(-1).astype(np.int64)
    for cell in lay.cells:
        _cell_marks(ax, lay, cell, colours[cell], a, v)
    ax.set_xticks(np.arange(-0.5, lay.width), minor=True)
    ax.set_yticks(np.arange(-0.5, lay.height), minor=True)
    ax.grid(which="minor", color="white", linewidth=2)
    ax.tick_params(which="both", bottom=False, left=False, labelbottom=False, labelleft=False)
    if title:
        ax.set_title(title)
    return im


def _cell_marks(
    ax: Any, lay: Layout, cell: int, colour: str, a: np.ndarray | None, v: np.ndarray | None
) -> None:
    """One cell's texts: T/G or the greedy arrow, S at the start, its value."""
    row, col = lay.coords(cell)
    if cell in lay.traps or cell in lay.goals:
        mark = "T" if cell in lay.traps else "G"
        ax.text(
            col, row - 0.12, mark, ha="center", va="center", color=colour, fontsize=18,
            fontweight="bold",
        )  # fmt: skip
    elif a is not None:
        ax.text(
            col, row - 0.12, ARROWS[a[cell]], ha="center", va="center", color=colour, fontsize=22
        )
    if cell == lay.start:
        ax.text(
            col - 0.42, row - 0.42, "S", ha="left", va="top", color=colour, fontsize=11,
            fontweight="bold",
        )  # fmt: skip
    if v is not None:
        ax.text(
            col, row + 0.28, f"{v[row, col]:.3g}", ha="center", va="center", color=colour,
            fontsize=10,
        )  # fmt: skip


def save(fig: Figure | bytes, path: str | Path, dpi: int = 120) -> Path:
    """Write the figure (format from the suffix; bytes: a rendered PNG), then release it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(fig, bytes):
        path.write_bytes(fig)
        return path
    fig.savefig(path, dpi=dpi)
    fig.clear()
    return path


def png_bytes(fig: Figure, dpi: int = 120) -> bytes:
    """The figure rendered as PNG (as `save` would write it), then released."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    fig.clear()
    return buf.getvalue()
