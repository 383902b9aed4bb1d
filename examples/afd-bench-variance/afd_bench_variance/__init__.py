"""afd-bench-variance: the ``variance`` selector, an action-blind control for afd_bench.

Also ``spread`` (a plain scikit-learn selector) and ``gridwalk``, a small domain with a
compiled kernel.
"""

from afd_bench_variance.gridwalk import GridWalk
from afd_bench_variance.plugin import SpreadSelector, VarianceSelector, normalised_entropy

__all__ = ["GridWalk", "SpreadSelector", "VarianceSelector", "normalised_entropy"]
