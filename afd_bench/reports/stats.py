"""Statistics over seeds, as pure functions (no plotting, no I/O).

In the spirit of rliable, metrics are plain functions of arrays of per-seed scores and the
uncertainty estimates are separate from any rendering:

- :func:`mean_ci` — mean and a Student-t confidence interval (the report itself prints the
  bootstrap intervals of :mod:`afd_bench.reports.rl_stats`);
- :func:`bootstrap_ci` — a percentile bootstrap interval for any statistic, from a seeded
  ``numpy.random.Generator`` (same seed, same interval);
- :func:`median` — the median of the values that exist (``None``/NaN are skipped);
- :func:`aggregate_curves` — learning curves of several seeds put on one x grid (episodes or
  steps) by step interpolation (last value carried forward) and summarised point by point
  (the page's bands are bootstrap bands on the same grid: :mod:`afd_bench.reports.curves`).

Missing values (``None`` or NaN) are dropped before any statistic: a run that never converged
has no "episodes to converge", and it is counted separately by the tables.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.special import stdtrit

__all__ = [
    "Interval",
    "CurveBand",
    "finite",
    "mean_ci",
    "t_quantile",
    "bootstrap_ci",
    "median",
    "step_interpolate",
    "common_grid",
    "aggregate_curves",
]


@dataclass(frozen=True)
class Interval:
    """A point estimate with a two-sided interval over ``n`` values.

    ``low``/``high`` are NaN when the interval is undefined (fewer than two values); ``mean``
    is NaN when there is no value at all.
    """

    mean: float
    low: float
    high: float
    n: int
    confidence: float = 0.95

    @property
    def half_width(self) -> float:
        """Half the interval's width (NaN if undefined)."""
        return (self.high - self.low) / 2.0

    @property
    def defined(self) -> bool:
        """Whether the interval (not just the mean) exists."""
        return bool(np.isfinite(self.low) and np.isfinite(self.high))


@dataclass(frozen=True)
class CurveBand:
    """Several seeds' learning curves on a common grid: mean and interval per grid point.

    ``n[i]`` is the number of curves defined at ``x[i]`` (a curve is undefined before its first
    point); ``mean``/``low``/``high`` are NaN where no curve is defined, and ``low``/``high``
    where fewer than two are.
    """

    x: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n: np.ndarray


def finite(values: Iterable[Any]) -> np.ndarray:
    """The values that are real numbers, as a float array (``None``, NaN and inf dropped)."""
    out = []
    for v in values:
        if v is None:
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if np.isfinite(f):
            out.append(f)
    return np.asarray(out, dtype=float)


def mean_ci(values: Iterable[Any], confidence: float = 0.95) -> Interval:
    """Mean and Student-t interval: ``mean ± t_{(1+c)/2, n-1} · s / sqrt(n)``.

    ``s`` is the sample standard deviation (``ddof=1``).  With one value the interval is
    undefined (NaN bounds), with none the mean is NaN too.  With zero spread the interval
    collapses onto the mean.
    """
    x = finite(values)
    n = int(x.size)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0, confidence)
    m = float(x.mean())
    if n == 1:
        return Interval(m, float("nan"), float("nan"), 1, confidence)
    sem = float(x.std(ddof=1)) / np.sqrt(n)
    half = t_quantile(confidence, n - 1) * sem
    return Interval(m, m - half, m + half, n, confidence)


@lru_cache(maxsize=1024)
def t_quantile(confidence: float, dof: int) -> float:
    """The two-sided Student-t quantile ``t_{(1+c)/2, dof}``.

    ``scipy.special.stdtrit`` is what ``scipy.stats.t.ppf`` computes (same bits), without
    importing ``scipy.stats`` (slow) or its per-call argument checks; cached because
    curves ask for the same few degrees of freedom thousands of times.
    """
    return float(stdtrit(dof, (1.0 + confidence) / 2.0))


def bootstrap_ci(
    values: Iterable[Any],
    rng: np.random.Generator | int,
    statistic: Callable[[np.ndarray], float] = np.mean,
    n_boot: int = 2000,
    confidence: float = 0.95,
) -> Interval:
    """Percentile bootstrap interval of ``statistic`` (resampling values with replacement).

    Args:
        values: per-seed scores (missing values dropped).
        rng: a ``numpy.random.Generator`` or an integer seed for one; the same seed gives the
            same interval.
        statistic: maps a 1-d array to a number (``np.mean``, ``np.median``, ...).
        n_boot: number of bootstrap resamples.
        confidence: the interval's coverage.

    Returns:
        ``Interval(statistic(values), low, high, n)``; bounds are NaN for fewer than two values.
    """
    if n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer, got {n_boot!r}")
    x = finite(values)
    n = int(x.size)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0, confidence)
    point = float(statistic(x))
    if n == 1:
        return Interval(point, float("nan"), float("nan"), 1, confidence)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    idx = gen.integers(0, n, size=(n_boot, n))
    boots = np.array([statistic(x[row]) for row in idx], dtype=float)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(boots, [alpha, 1.0 - alpha])
    return Interval(point, float(low), float(high), n, confidence)


def median(values: Iterable[Any]) -> float:
    """Median of the values that exist; NaN when none does."""
    x = finite(values)
    return float(np.median(x)) if x.size else float("nan")


def step_interpolate(x: Sequence[float], y: Sequence[float], grid: Sequence[float]) -> np.ndarray:
    """Value of the step function through ``(x, y)`` at each grid point.

    At grid point ``g`` the value is ``y`` of the last point with ``x <= g`` (last value
    carried forward: a run that stopped on convergence keeps its final policy); before the
    first point it is NaN.  ``x`` need not be sorted; ties keep the later point.
    """
    xs = np.asarray(x, dtype=float)
    ys = np.asarray(y, dtype=float)
    g = np.asarray(grid, dtype=float)
    if xs.size == 0:
        return np.full(g.shape, np.nan)
    order = np.argsort(xs, kind="stable")
    xs, ys = xs[order], ys[order]
    pos = np.searchsorted(xs, g, side="right") - 1
    out = np.where(pos >= 0, ys[np.clip(pos, 0, None)], np.nan)
    return out.astype(float)


def common_grid(
    curves: Sequence[Sequence[Mapping[str, Any]]], x: str = "episodes", max_points: int = 200
) -> np.ndarray:
    """An x grid for ``curves``: the union of their x values.

    When the union has more than ``max_points`` values (steps rarely coincide across seeds),
    ``max_points`` evenly spaced values over the same range instead.
    """
    if max_points < 2:
        raise ValueError(f"max_points must be at least 2, got {max_points!r}")
    xs = np.unique(finite(p.get(x) for c in curves for p in c))
    if xs.size <= max_points:
        return xs
    return np.linspace(xs[0], xs[-1], max_points)


def aggregate_curves(
    curves: Sequence[Sequence[Mapping[str, Any]]],
    x: str = "episodes",
    y: str = "metric",
    grid: Sequence[float] | None = None,
    confidence: float = 0.95,
    max_points: int = 200,
) -> CurveBand:
    """Mean and Student-t band of several seeds' curves on a common x grid.

    Args:
        curves: one list of curve points (dicts with keys ``x`` and ``y``) per seed.
        x: the x key (``"episodes"`` or ``"steps"``).
        y: the y key (``"metric"``, ``"policy_size"``).
        grid: the x values to evaluate at (default :func:`common_grid`).
        confidence: the band's coverage.
        max_points: size cap of the default grid.

    Returns:
        A :class:`CurveBand`; each curve is step-interpolated (last value carried forward).
    """
    g = common_grid(curves, x, max_points) if grid is None else np.asarray(grid, dtype=float)
    mean, low, high, n = _columns_ci(curve_matrix(curves, x, y, g), confidence)
    return CurveBand(g, mean, low, high, n)


def curve_matrix(
    curves: Sequence[Sequence[Mapping[str, Any]]], x: str, y: str, grid: np.ndarray
) -> np.ndarray:
    """Each curve step-interpolated on ``grid`` (last value carried forward): seeds x points."""
    rows = []
    for c in curves:
        pts = [
            (float(p[x]), float(p[y])) for p in c if p.get(x) is not None and p.get(y) is not None
        ]
        rows.append(step_interpolate([a for a, _ in pts], [b for _, b in pts], list(grid)))
    return np.vstack(rows) if rows else np.empty((0, grid.size))


def _columns_ci(mat: np.ndarray, confidence: float) -> tuple[np.ndarray, ...]:
    """:func:`mean_ci` of every column of ``mat``: mean, low, high and count arrays.

    Columns where every value is finite (nearly all of a learning curve's grid) are done at
    once; each becomes a contiguous row of the transpose, so numpy sums it in the same order
    as the 1-d array :func:`mean_ci` sees, and the numbers are the same to the last bit.  The
    other columns go through :func:`mean_ci` one by one.
    """
    k, size = mat.shape
    mean = np.full(size, np.nan)
    low = np.full(size, np.nan)
    high = np.full(size, np.nan)
    n = np.zeros(size, dtype=int)
    rows = np.ascontiguousarray(mat.T)
    whole = np.isfinite(rows).all(axis=1) if k >= 2 else np.zeros(size, dtype=bool)
    if whole.any():
        full = rows[whole]
        m = full.mean(axis=1)
        half = t_quantile(confidence, k - 1) * (full.std(axis=1, ddof=1) / np.sqrt(k))
        mean[whole], low[whole], high[whole], n[whole] = m, m - half, m + half, k
    for i in np.flatnonzero(~whole):
        iv = mean_ci(rows[i], confidence)
        mean[i], low[i], high[i], n[i] = iv.mean, iv.low, iv.high, iv.n
    return mean, low, high, n
