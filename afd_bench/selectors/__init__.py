"""Feature selectors: scikit-learn estimators that choose the features teachers rely on."""

from afd_bench.selectors.base import DemoSelector

__all__ = ["DemoSelector"]
