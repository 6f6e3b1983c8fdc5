"""Grid World map with the state values as a heat map and the greedy policy as arrows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from tdrg.envs.gridworld import ARROWS, GridWorld

CMAP = "viridis"


def _text_colour(rgba: tuple[float, float, float, float]) -> str:
    """Black on light cells, white on dark ones."""
    r, g, b, _ = rgba
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def policy_values_figure(
    world: GridWorld, values: np.ndarray, greedy: np.ndarray, title: str = ""
) -> Figure:
    """The map coloured by V per cell (numbers written in), arrows of the greedy action.

    `values` and `greedy` have one entry per cell (row-major); terminal cells show T (trap) or
    G (goal) and their value, the start cell an S beside its arrow.
    """
    lay = world.layout
    v = np.asarray(values, dtype=np.float64).reshape(lay.height, lay.width)
    a = np.asarray(greedy).reshape(-1).astype(np.int64)
    # fixed axes, not a layout engine: constrained layout doubles the drawing time
    fig = Figure(figsize=(1.2 * lay.width + 1.6, 1.2 * lay.height + 0.8))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.78, 0.86))
    cax = fig.add_axes((0.84, 0.08, 0.025, 0.78))
    norm = Normalize(vmin=float(v.min()), vmax=float(v.max()) if v.max() > v.min() else None)
    im = ax.imshow(v, cmap=CMAP, norm=norm)
    cmap = im.get_cmap()
    traps, goals = set(lay.traps), set(lay.goals)
    for cell in lay.cells:
        row, col = lay.coords(cell)
        colour = _text_colour(cmap(norm(v[row, col])))
        if cell in traps or cell in goals:
            mark = "T" if cell in traps else "G"
            ax.text(
                col,
                row - 0.12,
                mark,
                ha="center",
                va="center",
                color=colour,
                fontsize=18,
                fontweight="bold",
            )
        else:
            ax.text(
                col,
                row - 0.12,
                ARROWS[a[cell]],
                ha="center",
                va="center",
                color=colour,
                fontsize=22,
            )
        if cell == lay.start:
            ax.text(
                col - 0.42,
                row - 0.42,
                "S",
                ha="left",
                va="top",
                color=colour,
                fontsize=11,
                fontweight="bold",
            )
        ax.text(
            col,
            row + 0.28,
            f"{v[row, col]:.3g}",
            ha="center",
            va="center",
            color=colour,
            fontsize=10,
        )
    ax.set_xticks(np.arange(-0.5, lay.width), minor=True)
    ax.set_yticks(np.arange(-0.5, lay.height), minor=True)
    ax.grid(which="minor", color="white", linewidth=2)
    ax.tick_params(which="both", bottom=False, left=False, labelbottom=False, labelleft=False)
    fig.colorbar(im, cax=cax, label="V(s) = max Q(s, ·)")
    if title:
        ax.set_title(title)
    return fig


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
