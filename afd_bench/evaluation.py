"""The shared evaluation and training loop, where plugin authors import them from.

They live in :mod:`afd_bench.solvers.evaluation`; this module keeps the import path the
plugin docs show (``from afd_bench.evaluation import train_loop``).
"""

from afd_bench.solvers.evaluation import (
    ConvergenceMonitor,
    Evaluation,
    Z,
    evaluate,
    play_episode,
    train_loop,
)

__all__ = ["Z", "ConvergenceMonitor", "Evaluation", "evaluate", "play_episode", "train_loop"]
