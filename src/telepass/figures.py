"""Conventions of every telepass figure, and how it is made and saved without pyplot.

Figures are `matplotlib.figure.Figure` objects made directly, never through pyplot, so
telepass neither switches the user's backend nor registers figures with pyplot; files are
written through the Agg (or SVG, PDF) canvas the format needs. Legends sit outside the axes,
to the right, so they never cover data; figure titles are wrapped to the figure's width;
files are byte-identical on rerun (no dates in SVG/PDF, fixed SVG id salt).
"""

from __future__ import annotations

import textwrap
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 120
# Reproducible files: no creation date, SVG ids hashed with a fixed salt.
_METADATA = {".svg": {"Date": None}, ".pdf": {"CreationDate": None}}
_SVG_SALT = "telepass"


def new_figure(figsize: tuple[float, float]) -> Figure:
    """An empty figure with constrained layout, attached to an Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path | None) -> Figure:
    """Save `fig` (format from the suffix) if `path`; the same figure gives the same bytes."""
    if path is not None:
        import matplotlib

        suffix = Path(path).suffix.lower()
        with matplotlib.rc_context({"svg.hashsalt": _SVG_SALT}), _laid_out(fig, suffix):
            fig.savefig(path, dpi=DPI, metadata=_METADATA.get(suffix))
    return fig


@contextmanager
def _laid_out(fig: Figure, suffix: str):
    """For a PNG of a figure of `new_figure`: the constrained layout computed once, at the
    file's dpi, and held while saving (no layout engine). With one, savefig draws the whole
    figure once more, without rendering, just to lay it out; the file is the same, byte for
    byte."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    engine = fig.get_layout_engine()
    if (suffix != ".png" or type(fig.canvas) is not FigureCanvasAgg
            or not isinstance(engine, ConstrainedLayoutEngine)):
        yield
        return
    dpi = fig.dpi
    fig.set_dpi(DPI)
    try:
        engine.execute(fig)
        fig.set_layout_engine(None)  # no engine at all: savefig draws once
        yield
    finally:
        fig.set_layout_engine(engine)
        fig.set_dpi(dpi)


def legend(ax, **kwargs) -> None:
    """The axes' legend outside it, to the right of its top (constrained layout makes room)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
              **kwargs)


def title(fig: Figure, text: str, fontsize: float = 10) -> None:
    """Figure title wrapped to the figure's width, so it is never cut; a `$` in it (a
    scenario's name) is a dollar sign, not mathtext."""
    chars = int(fig.get_figwidth() * 72 / (0.6 * fontsize))
    fig.suptitle("\n".join(textwrap.wrap(text, chars)), fontsize=fontsize, parse_math=False)
