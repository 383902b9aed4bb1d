"""afd-bench-variance: the ``variance`` selector, an action-blind control for afd_bench."""

from afd_bench_variance.plugin import SpreadSelector, VarianceSelector, normalised_entropy

__all__ = ["SpreadSelector", "VarianceSelector", "normalised_entropy"]
