"""A linear model that ranks the right one of a cloud's candidates over the others: logistic regression
without intercept on feature differences, its regularisation chosen by cross-validation over the clouds.

The upright model (``upright.fit_upright``: the true up axis over five wrong ones) and the front model
(``front.fit_front``: the front over its half turn) are fitted this way.
"""
from __future__ import annotations

from typing import Callable, Sequence, TypeVar

import numpy as np

C_GRID = (0.01, 0.1, 1.0)  # inverse regularisation strengths tried by cross-validation
FOLDS = 5

Cloud = TypeVar("Cloud")


def fit_pairwise(clouds: Sequence[Cloud], pairs: Callable[[Sequence[Cloud]], tuple[np.ndarray, np.ndarray]],
                 is_right: Callable[[np.ndarray, Cloud], bool], seed: int = 0) -> tuple[np.ndarray, float, float]:
    """clouds: one record each; pairs(clouds) -> (X (M, F) feature differences, y (M,) 1 where the
    first is the right one); is_right(w, cloud): whether weights w (F,) pick that cloud's right
    candidate. C from ``C_GRID`` by ``FOLDS``-fold cross-validation (folds seeded) -> (w (F,), C, the
    cross-validated share of clouds it gets right)."""
    from sklearn.linear_model import LogisticRegression

    def fit(chosen: Sequence[Cloud], C: float) -> np.ndarray:
        return LogisticRegression(C=C, fit_intercept=False, max_iter=20000).fit(*pairs(chosen)).coef_[0]

    folds = np.random.default_rng(seed).permutation(len(clouds)) % FOLDS
    best = (-1.0, C_GRID[0])
    for C in C_GRID:
        right = 0
        for k in range(FOLDS):
            w = fit([c for c, fold in zip(clouds, folds) if fold != k], C)
            right += sum(bool(is_right(w, c)) for c, fold in zip(clouds, folds) if fold == k)
        best = max(best, (right / len(clouds), C))
    return fit(clouds, best[1]), best[1], best[0]
