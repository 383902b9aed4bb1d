"""A matplotlib figure as safe inline SVG, for a page or notebook of one's own.

The report's own figures are written directly as SVG (:mod:`afd_bench.reports.svg`, in
milliseconds); this module is for drawing with matplotlib instead (a plugin's extra figure,
a notebook).  It never touches ``pyplot`` (no global figure manager, no GUI backend): a
``matplotlib.figure.Figure`` is rendered straight to SVG text by :func:`render_svg`.
Rendering is deterministic — a fixed ``svg.hashsalt`` derived from the figure's key, no date
in the metadata, text kept as ``<text>`` elements — and every id inside the SVG is prefixed
with the figure's key, so several figures can be inlined into one HTML page.  Text is never
parsed as mathtext (``$`` in a feature name stays a dollar sign); matplotlib escapes text
(``&``, ``<``, ``>``) when it writes SVG, so any name shows as text.  The output still passes
the page's guard (:func:`afd_bench.reports.svg.check_svg`), which refuses markup the figures
never write: script or foreign-object elements, event-handler attributes, links other than
in-figure ``#id`` references and embedded ``data:image/``.
"""

from __future__ import annotations

import hashlib
import io
import re
from collections.abc import Callable
from typing import Any

import matplotlib as mpl
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from afd_bench.reports.heatmaps import cell_grid, parse_cell
from afd_bench.reports.svg import check_svg as _check_svg

__all__ = ["render_svg", "axes_svg", "parse_cell", "cell_grid"]

_RC: dict[str, Any] = {
    "svg.fonttype": "none",
    "text.parse_math": False,
    "text.usetex": False,
    "font.size": 9,
    "font.family": "sans-serif",
    "font.sans-serif": ["DejaVu Sans", "Arial", "Helvetica"],
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.bbox": "standard",
    "figure.autolayout": False,  # so that removing the layout engine leaves none
    "figure.constrained_layout.use": False,
}


def render_svg(
    draw: Callable[[Figure], Any], key: str, size: tuple[float, float] = (6.0, 3.6)
) -> str:
    """Draw a figure with ``draw(fig)`` and return it as inline SVG markup.

    Args:
        draw: fills the figure (add axes and call the ``plot_*`` helpers).
        key: a name unique within the page; it seeds the SVG ids (same key, same output).
        size: figure size in inches.

    Returns:
        The ``<svg>`` element, without XML prolog or doctype, ids prefixed with the key.
    """
    tag = "f" + hashlib.sha256(key.encode()).hexdigest()[:10]
    rc: Any = {**_RC, "svg.hashsalt": tag, "svg.id": tag}
    with mpl.rc_context(rc):
        fig = Figure(figsize=size, layout="constrained")
        FigureCanvasSVG(fig)  # text is measured as the SVG writer measures it
        draw(fig)
        # Lay out once, then save without a layout engine: ``savefig`` would otherwise draw
        # the whole figure an extra time (rendering switched off) just to run the layout.
        # The positions, and so the SVG, are the same.
        engine = fig.get_layout_engine()
        if engine is not None:
            engine.execute(fig)
        fig.set_layout_engine(None)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    text = buf.getvalue()
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    text = _prefix_ids(text, tag)
    _check_svg(text)
    return text


def axes_svg(
    plot: Callable[..., Any], key: str, size: tuple[float, float] = (6.0, 3.6), **kwargs: Any
) -> str:
    """Inline SVG of one axes drawn by ``plot(ax, **kwargs)`` (one of the ``plot_*`` helpers)."""

    def draw(fig: Figure) -> None:
        plot(fig.add_subplot(), **kwargs)

    return render_svg(draw, key, size)


def _prefix_ids(svg: str, tag: str) -> str:
    """Prefix every id, ``href="#..."`` and ``url(#...)`` with ``tag`` (unique on the page)."""
    svg = re.sub(r'\bid="(?!' + tag + r'")([^"]+)"', lambda m: f'id="{tag}-{m.group(1)}"', svg)
    svg = re.sub(r'href="#([^"]+)"', lambda m: f'href="#{tag}-{m.group(1)}"', svg)
    return re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{tag}-{m.group(1)})", svg)
