"""Learning curves of several seeds on one grid, with a bootstrap band of their mean.

Each seed's curve is a step function (its last evaluation carried forward,
:func:`afd_bench.reports.stats.step_interpolate`) put on a common x grid; at every grid point
the band is the 95% percentile bootstrap interval of the mean over the seeds defined there,
the same estimate as the report's tables (resampling seeds, seeded, so the page is
reproducible).  With fewer than ``MIN_SEEDS`` seeds at a point the band is left out there:
three seeds do not make an interval.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from afd_bench.reports.rl_stats import MIN_SEEDS
from afd_bench.reports.stats import CurveBand, common_grid, curve_matrix

__all__ = ["bootstrap_curves", "BAND_BOOT"]

#: resamples per band (a band is drawn, not printed: fewer than the tables' intervals)
BAND_BOOT = 500


def bootstrap_curves(
    curves: Sequence[Sequence[Mapping[str, Any]]],
    x: str = "episodes",
    y: str = "metric",
    max_points: int = 200,
    n_boot: int = BAND_BOOT,
    confidence: float = 0.95,
    seed: int = 0,
) -> CurveBand:
    """Mean of the seeds' curves on a common grid, with a percentile bootstrap band."""
    grid = common_grid(curves, x, max_points)
    mat = curve_matrix(curves, x, y, grid)
    k = mat.shape[0]
    defined = np.isfinite(mat)
    n = defined.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, np.nansum(mat, axis=0) / np.maximum(n, 1), np.nan)
    low = np.full(grid.size, np.nan)
    high = np.full(grid.size, np.nan)
    if k >= MIN_SEEDS:
        idx = np.random.default_rng(seed).integers(0, k, size=(n_boot, k))
        draws = mat[idx]  # (n_boot, k, points)
        ok = np.isfinite(draws)
        counts = ok.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            boot = np.where(ok, draws, 0.0).sum(axis=1) / counts
        boot[counts == 0] = np.nan
        alpha = (1.0 - confidence) / 2.0
        enough = n >= MIN_SEEDS
        whole = enough & np.isfinite(boot).all(axis=0)
        partial = enough & ~whole
        if whole.any():
            lo, hi = np.quantile(boot[:, whole], [alpha, 1.0 - alpha], axis=0)
            low[whole], high[whole] = lo, hi
        if partial.any():  # a resample of only the seeds not yet started there: left out
            lo, hi = np.nanquantile(boot[:, partial], [alpha, 1.0 - alpha], axis=0)
            low[partial], high[partial] = lo, hi
    return CurveBand(grid, mean, low, high, n)
