"""Selection problems whose answer is known, shared by the selector tests."""

import numpy as np


def two_feature_problem(seed=0, n=2400, p=8, copy=True):
    """Action = f(x0, x1) with 5% noise; x5 is an exact copy of x0 when ``copy``."""
    rng = np.random.default_rng(seed)
    X = rng.integers(0, 4, (n, p))
    if copy:
        X[:, 5] = X[:, 0]
    y = (X[:, 0] > 1).astype(int) * 2 + (X[:, 1] > 1)
    noise = rng.random(n) < 0.05
    y[noise] = rng.integers(0, 4, noise.sum())
    episodes = np.arange(n) // 40
    return X, y, episodes
