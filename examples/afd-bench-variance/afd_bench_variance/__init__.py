"""afd-bench-variance: the ``variance`` selector, an action-blind control for afd_bench."""

from afd_bench_variance.plugin import VarianceSelector, normalised_entropy

__all__ = ["VarianceSelector", "normalised_entropy"]
