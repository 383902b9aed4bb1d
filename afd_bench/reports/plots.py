"""Plots for the report: helpers that take and return a matplotlib ``ax``, and inline SVG.

The helpers never touch ``pyplot`` (no global figure manager, no GUI backend): figures are
``matplotlib.figure.Figure`` objects rendered straight to SVG text by :func:`render_svg`.
Rendering is deterministic — a fixed ``svg.hashsalt`` derived from the figure's key, no date
in the metadata, text kept as ``<text>`` elements — and every id inside the SVG is prefixed
with the figure's key, so several figures can be inlined into one HTML page.  Text is never
parsed as mathtext (``$`` in a feature name stays a dollar sign); matplotlib escapes text
(``&``, ``<``, ``>``) when it writes SVG, so any name shows as text (``<script>`` or
``javascript:`` in a label included).  :func:`render_svg` still parses its output and refuses
markup the plots never write (``_check_svg``): script or foreign-object elements, event-handler
attributes, links other than in-figure ``#id`` references and embedded ``data:image/``.

Plots: learning curves (metric vs episodes or steps, mean with CI band per method; the
paper's Fig. 3), policy size vs steps (Fig. 4), selected-feature frequency bars, and for
Frogger-style feature names (``3u2l``, ``X1r``, ``1uX``) a map of the cells around the frog
coloured by how often each cell was chosen.
"""

from __future__ import annotations

import hashlib
import io
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from xml.etree import ElementTree

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from afd_bench.errors import AfdBenchError
from afd_bench.reports.stats import CurveBand, aggregate_curves

__all__ = [
    "render_svg",
    "axes_svg",
    "plot_band",
    "plot_learning_curves",
    "plot_policy_size",
    "plot_feature_frequency",
    "parse_cell",
    "cell_grid",
    "plot_cell_map",
]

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
_COLORS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def _safe_label(text: Any) -> str:
    """A legend label matplotlib will show (it hides labels that start with ``_``)."""
    s = str(text)
    return " " + s if s.startswith("_") else s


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


#: elements matplotlib's SVG never contains and a page must not inline
_ACTIVE = {"script", "foreignobject", "iframe", "object", "embed", "handler", "listener"}


def _check_svg(text: str) -> None:
    """Refuse SVG with active content our plots never write; text content is not looked at.

    Checked on the parsed document, so a label reading ``javascript:`` or ``<script>`` (which
    matplotlib escapes into text) passes; an element, attribute or link that could run code
    does not.
    """
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise AfdBenchError(
            f"refusing to inline an SVG figure that is not valid XML ({exc})"
        ) from None
    for el in root.iter():
        tag = str(el.tag).rpartition("}")[2].lower()
        if tag in _ACTIVE:
            raise AfdBenchError(f"refusing to inline an SVG figure with a <{tag}> element")
        for name, value in el.attrib.items():
            attr = name.rpartition("}")[2].lower()
            if attr.startswith("on"):
                raise AfdBenchError(f"refusing to inline an SVG figure with an {attr} attribute")
            if attr == "href" and not value.startswith(("#", "data:image/")):
                raise AfdBenchError("refusing to inline an SVG figure that links outside itself")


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


def plot_band(
    ax: Any,
    band: CurveBand,
    label: str,
    color: str | None = None,
    scale: float = 1.0,
    bounds: tuple[float | None, float | None] = (None, None),
) -> Any:
    """Draw a mean line (as steps) with its CI band.

    Args:
        ax: matplotlib axes.
        band: from :func:`afd_bench.reports.stats.aggregate_curves`.
        label: legend label.
        color: line and band colour.
        scale: multiplies y (100 turns a fraction into percent).
        bounds: the quantity's range (after scaling); the band is clipped to it, since a
            Student-t band over few seeds can leave it (a negative policy size).
    """
    ok = np.isfinite(band.mean)
    if not ok.any():
        return ax
    x = band.x[ok]
    ax.plot(
        x,
        band.mean[ok] * scale,
        drawstyle="steps-post",
        color=color,
        lw=1.6,
        label=_safe_label(label),
    )
    lo, hi = band.low[ok] * scale, band.high[ok] * scale
    defined = np.isfinite(lo) & np.isfinite(hi)
    if defined.any():
        lo, hi = np.clip(lo, bounds[0], bounds[1]), np.clip(hi, bounds[0], bounds[1])
        ax.fill_between(
            x,
            np.where(defined, lo, np.nan),
            np.where(defined, hi, np.nan),
            step="post",
            color=color,
            alpha=0.2,
            lw=0,
        )
    return ax


def plot_learning_curves(
    ax: Any,
    curves: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
    x: str = "episodes",
    metric: str = "return",
    references: Mapping[str, float] | None = None,
    max_points: int = 200,
) -> Any:
    """Metric vs ``x`` (``episodes`` or ``steps``), one mean ± 95% CI band per method.

    Args:
        ax: matplotlib axes.
        curves: method label -> one curve (list of point dicts) per seed.
        x: the x key.
        metric: ``"success_rate"`` plots percent; anything else the raw value.
        references: method label -> level drawn as a dashed line (methods without a curve,
            e.g. the teachers and direct LfD).
        max_points: grid size cap per method.
    """
    scale = 100.0 if metric == "success_rate" else 1.0
    bounds = (0.0, 100.0) if metric == "success_rate" else (None, None)
    i = 0
    for i, (label, cs) in enumerate(curves.items()):
        band = aggregate_curves(cs, x=x, y="metric", max_points=max_points)
        plot_band(ax, band, label, _COLORS[i % len(_COLORS)], scale, bounds)
    for j, (label, level) in enumerate((references or {}).items()):
        if level is not None and np.isfinite(level):
            ax.axhline(
                float(level) * scale,
                ls="--",
                lw=1.1,
                color=_COLORS[(i + 1 + j) % len(_COLORS)],
                label=_safe_label(label),
            )
    ax.set_xlabel("training episodes" if x == "episodes" else "environment steps")
    ax.set_ylabel("success rate (%)" if metric == "success_rate" else "return")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    return ax


def plot_policy_size(
    ax: Any,
    curves: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
    log_y: bool = False,
    max_points: int = 200,
) -> Any:
    """Policy size (stored state-action values) vs environment steps, mean ± CI per method."""
    for i, (label, cs) in enumerate(curves.items()):
        band = aggregate_curves(cs, x="steps", y="policy_size", max_points=max_points)
        plot_band(ax, band, label, _COLORS[i % len(_COLORS)], bounds=(0.0, None))
    if log_y:
        ax.set_yscale("symlog", linthresh=1.0)
        # the default log labels are mathtext, which the report keeps switched off
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
    ax.set_xlabel("environment steps")
    ax.set_ylabel("policy size (state-action values)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    return ax


def plot_feature_frequency(ax: Any, freq: Any, top: int = 20) -> Any:
    """Horizontal bars: fraction of seeds in which each selector kept each feature.

    ``freq`` is a :func:`afd_bench.reports.tables.feature_frequency` DataFrame; the ``top``
    features chosen most often (over all selectors) are shown, most frequent on top.
    """
    if freq.empty:
        return ax
    totals = freq.groupby("feature")["count"].sum()
    feats = sorted(totals.index, key=lambda f: (-totals[f], f))[:top]
    selectors = sorted(freq["selector"].unique())
    height = 0.8 / max(1, len(selectors))
    pos = np.arange(len(feats))
    for i, sel in enumerate(selectors):
        sub = freq[freq["selector"] == sel].set_index("feature")["fraction"]
        vals = [100.0 * float(sub.get(f, 0.0)) for f in feats]
        ax.barh(
            pos + i * height,
            vals,
            height=height,
            color=_COLORS[i % len(_COLORS)],
            label=_safe_label(sel),
        )
    ax.set_yticks(pos + height * (len(selectors) - 1) / 2, [str(f) for f in feats])
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("chosen in % of seeds")
    ax.legend(fontsize=7, loc="lower right")
    return ax


_CELL = re.compile(r"^(?:X|(\d+)([ud]))(?:X|(\d+)([lr]))$")


def parse_cell(name: str) -> tuple[int, int] | None:
    """Parse a Frogger cell feature name into (rows up, columns right) from the frog.

    ``3u2l`` is three rows up and two columns left: ``(3, -2)``; ``X1r`` the cell just right
    (same row): ``(0, 1)``; ``1uX`` the cell just above: ``(1, 0)``; ``2d`` rows count down
    (negative).  Names of another form give None.
    """
    m = _CELL.match(str(name))
    if m is None:
        return None
    rows = 0 if m.group(1) is None else int(m.group(1)) * (1 if m.group(2) == "u" else -1)
    cols = 0 if m.group(3) is None else int(m.group(3)) * (1 if m.group(4) == "r" else -1)
    return rows, cols


def _offset_label(v: int, axis: str) -> str:
    if v == 0:
        return "X"
    return f"{abs(v)}{('u' if v > 0 else 'd') if axis == 'row' else ('r' if v > 0 else 'l')}"


def cell_grid(
    fractions: Mapping[str, float], names: Sequence[str] = (), margin: int = 1
) -> tuple[np.ndarray, list[int], list[int]]:
    """The cells around the frog as a matrix of "chosen in this fraction of seeds".

    Args:
        fractions: cell feature name -> fraction of seeds it was chosen (names that do not
            parse are ignored).
        names: every cell feature of the domain (bounds the map); optional.
        margin: cells shown beyond the chosen ones (and the frog) on each side.

    Returns:
        ``(grid, rows, cols)``: ``grid[i, j]`` is the fraction for row offset ``rows[i]``
        (top row first, i.e. furthest up) and column offset ``cols[j]`` (left first); NaN for
        the frog's own cell and for cells that are not features.
    """
    chosen: dict[tuple[int, int], float] = {}
    for n, f in fractions.items():
        cell = parse_cell(n)
        if cell is not None:
            chosen[cell] = float(f)
    known = {c for c in map(parse_cell, names) if c is not None} | set(chosen)
    pts = [p for p, f in chosen.items() if f > 0] + [(0, 0)]
    r_lo, r_hi = min(p[0] for p in pts) - margin, max(p[0] for p in pts) + margin
    c_lo, c_hi = min(p[1] for p in pts) - margin, max(p[1] for p in pts) + margin
    if known:
        r_lo = max(r_lo, min(p[0] for p in known))
        r_hi = min(r_hi, max(p[0] for p in known))
        c_lo = max(c_lo, min(p[1] for p in known))
        c_hi = min(c_hi, max(p[1] for p in known))
    r_lo, r_hi, c_lo, c_hi = min(r_lo, 0), max(r_hi, 0), min(c_lo, 0), max(c_hi, 0)
    rows = list(range(r_hi, r_lo - 1, -1))
    cols = list(range(c_lo, c_hi + 1))
    grid = np.full((len(rows), len(cols)), np.nan)
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            if (r, c) != (0, 0) and (not known or (r, c) in known):
                grid[i, j] = chosen.get((r, c), 0.0)
    return grid, rows, cols


def plot_cell_map(
    ax: Any, fractions: Mapping[str, float], names: Sequence[str] = (), title: str = ""
) -> Any:
    """Map of the cells around the frog (``F``), coloured by how often each was chosen."""
    grid, rows, cols = cell_grid(fractions, names)
    shown = np.ma.masked_invalid(grid * 100.0)
    cmap = mpl.colormaps["Greens"].with_extremes(bad="#eeeeee")
    im = ax.imshow(shown, cmap=cmap, vmin=0, vmax=100, aspect="equal", interpolation="nearest")
    fi, fj = rows.index(0), cols.index(0)
    ax.text(fj, fi, "F", ha="center", va="center", fontsize=9, fontweight="bold", color="#b00000")
    for i in range(len(rows)):
        for j in range(len(cols)):
            v = grid[i, j]
            if np.isfinite(v) and v > 0:
                ax.text(
                    j,
                    i,
                    f"{100 * v:.0f}",
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="white" if v > 0.6 else "black",
                )
    ax.set_xticks(range(len(cols)), [_offset_label(c, "col") for c in cols], fontsize=7)
    ax.set_yticks(range(len(rows)), [_offset_label(r, "row") for r in rows], fontsize=7)
    ax.grid(False)
    ax.set_title(str(title), fontsize=9)
    ax.figure.colorbar(im, ax=ax, shrink=0.8, label="chosen in % of seeds")
    return ax
