"""L1-penalised multinomial logistic regression on a sparse (one-hot) design, fast along a path.

The objective is the one scikit-learn's ``LogisticRegression(l1_ratio=1.0)`` minimises::

    sum_i w_i * log_loss(y_i, softmax(z_i @ W + b)) + ||W||_1 / C        (b unpenalised)

with one coefficient per column and class.  scikit-learn's only solver for it, ``saga``, makes
a pass over every column per epoch and needs hundreds of epochs at weak penalties.  Here:

- **Working set** (as in celer and skglm): the problem is solved on the columns that are
  non-zero or break the optimality conditions most; one sparse product then checks the
  conditions on every column (``|gradient| <= 1/C`` for a zero coefficient) and the set grows
  until none is broken by more than ``tol``.  Most one-hot columns never enter any work.
- **Duplicate rows** of the working-set columns (same one-hot pattern, same class) are merged
  into one row with the summed weight, which leaves the objective unchanged.
- **On the working set**: the columns are centred, which changes nothing (the intercept is
  free) but decouples the intercept; the loss is majorised by Böhning's bound (the Hessian of
  the multinomial log-loss is at most ``I / 2``; Krishnapuram et al. 2005, "Sparse multinomial
  logistic regression"), so each step is a lasso in the fixed Gram matrix of the working set,
  solved by scikit-learn's coordinate descent (the solver ``enet_path`` runs with the Gram
  precomputed, called directly).  The
  steps are accelerated (FISTA with adaptive restart) and the bound is scaled down while the
  loss still lies under it.

Everything is deterministic: cyclic coordinate descent, no sampling, and BLAS held to one
thread (its products are small and thin; on a shared machine extra threads cost far more than
they give, and a fixed thread count keeps the rounding, hence the result, the same).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_factor, cho_solve
from sklearn import config_context
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import _cd_fast, enet_path
from threadpoolctl import ThreadpoolController

#: loosest relative duality-gap tolerance and the sweep cap of each coordinate-descent lasso;
#: a fit to ``tol`` solves its lasso steps to ``min(CD_TOL, 1e-3 * tol**2)``, since an inexact
#: step leaves a floor under the optimality conditions
CD_TOL, CD_MAX_ITER = 1e-7, 300


@dataclass
class Design:
    """A training set prepared once and then fitted at many C.

    ``Z`` is the (sparse) design, ``y`` class codes ``0..n_classes-1``, each of which must
    occur (the caller drops absent classes, as scikit-learn does); ``sample_weight`` is
    optional.
    """

    Z: sp.spmatrix | np.ndarray
    y: np.ndarray
    n_classes: int
    sample_weight: np.ndarray | None = None
    ZT: sp.csr_matrix = field(init=False, repr=False)

    def __post_init__(self):
        self.Z = sp.csr_matrix(self.Z, dtype=np.float64)
        self.ZT = self.Z.T.tocsr()
        n = self.Z.shape[0]
        self.y = np.asarray(self.y, dtype=np.int64)
        if (
            self.y.shape != (n,)
            or self.y.min(initial=0) < 0
            or self.y.max(initial=0) >= self.n_classes
        ):
            raise ValueError(f"y must hold one class code in 0..{self.n_classes - 1} per row")
        self.w = (
            np.ones(n)
            if self.sample_weight is None
            else np.asarray(self.sample_weight, dtype=np.float64)
        )
        self.total = float(self.w.sum())
        self.mean = (self.ZT @ self.w) / self.total  # weighted column means, for centring
        freq = np.bincount(self.y, weights=self.w, minlength=self.n_classes) / self.total
        if np.any(freq <= 0):
            raise ValueError("every class must occur in the training set")
        self.null_intercept = np.log(freq) - np.log(freq).mean()


@dataclass
class Solution:
    """Coefficients (columns x classes), intercepts, solver iterations, working-set rounds."""

    coef: np.ndarray
    intercept: np.ndarray
    n_iter: int
    n_rounds: int

    def decision(self, Z) -> np.ndarray:
        return np.asarray(Z @ self.coef) + self.intercept

    def predict(self, Z) -> np.ndarray:
        """Class codes of the largest score (ties: the lowest code, as numpy's argmax)."""
        return np.argmax(self.decision(Z), axis=1)


def _loss_residual(eta: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray]:
    """Weighted multinomial log-loss at scores ``eta`` and its gradient in ``eta``."""
    rows = np.arange(len(y))
    top = eta.max(axis=1)
    E = np.exp(eta - top[:, None])
    total = E.sum(axis=1)
    loss = float(w @ (np.log(total) + top - eta[rows, y]))
    E *= (w / total)[:, None]
    E[rows, y] -= w
    return loss, E


def _violation(G: np.ndarray, W: np.ndarray, lam: float) -> np.ndarray:
    """Per-coefficient distance of ``-G`` from the subdifferential of ``lam * |W|``."""
    return np.where(W != 0, np.abs(G + lam * np.sign(W)), np.maximum(np.abs(G) - lam, 0.0))


class _GramLasso:
    """``argmin_V <G, V - W> + h/2 sum_k (V - W)_k' M (V - W)_k + lam |V|_1``, per class.

    scikit-learn's lasso in Gram form, ``1/2 v'Av - q'v + 1/2 y'y`` with ``A = hM`` and
    ``q = hMW - G``, solved by its coordinate descent (as ``enet_path`` with the Gram
    precomputed).  That solver reads the design only for its shape and the target only for
    ``y'y``, the scale of its duality gap, which is set to ``q'A^+q`` (what the unpenalised
    quadratic can gain), so ``gap_tol`` is relative.
    """

    def __init__(self, M: np.ndarray):
        self.M = M
        ridge = 1e-10 * max(float(np.diag(M).max(initial=0.0)), 1.0)
        self.factor = cho_factor(M + ridge * np.eye(len(M)))
        self.shape = np.zeros((1, len(M)))

    def solve(
        self, h: float, W: np.ndarray, G: np.ndarray, lam: float, gap_tol: float
    ) -> np.ndarray:
        A = np.ascontiguousarray(h * self.M)
        Q = h * (self.M @ W) - G
        scale = np.maximum((Q * cho_solve(self.factor, Q)).sum(axis=0) / h, 0.0)
        QT = np.ascontiguousarray(Q.T)
        out = np.empty_like(W)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            for k in range(W.shape[1]):
                out[:, k] = _lasso_gram(A, QT[k], np.sqrt(scale[k : k + 1]), lam, W[:, k], gap_tol)
        return out


def _lasso_enet_path(A, q, y, lam, w0, gap_tol):
    """scikit-learn's lasso ``enet_path`` with the Gram ``A`` and ``X'y = q`` (one row)."""
    with config_context(skip_parameter_validation=True):
        _, coefs, _ = enet_path(
            np.zeros((1, len(A))),
            y,
            l1_ratio=1.0,
            alphas=[lam],
            precompute=A,
            Xy=q,
            coef_init=w0.copy(),
            check_input=False,
            max_iter=CD_MAX_ITER,
            tol=gap_tol,
        )
    return coefs[:, 0]


def _lasso_direct(A, q, y, lam, w0, gap_tol):
    """The coordinate descent ``_lasso_enet_path`` runs, called with the same arguments."""
    w, _, _, _ = _cd_fast.enet_coordinate_descent_gram(
        w0.copy(), lam * 1.0 * 1, lam * (1.0 - 1.0) * 1, A, q, y, CD_MAX_ITER, gap_tol,
        np.random.mtrand._rand, False, False, True,
    )  # fmt: skip
    return w


def _lasso_gram(A, q, y, lam, w0, gap_tol):
    """``_lasso_direct`` where it gives what ``_lasso_enet_path`` gives, else the latter.

    The direct call skips ``enet_path``'s checks (which cost more than the solve); whether
    this scikit-learn's ``enet_path`` passes the same arguments is checked once, on a small
    problem, bit for bit.
    """
    global _DIRECT
    if _DIRECT is None:
        rng = np.random.default_rng(0)
        B = rng.normal(size=(12, 6))
        A0, q0, w00 = B.T @ B, rng.normal(size=6), np.zeros(6)
        y0 = np.array([3.0])
        try:
            same = np.array_equal(
                _lasso_direct(A0, q0, y0, 0.5, w00, 1e-9),
                _lasso_enet_path(A0, q0, y0, 0.5, w00, 1e-9),
            )
        except (TypeError, ValueError, AttributeError):
            same = False
        _DIRECT = same
    return (_lasso_direct if _DIRECT else _lasso_enet_path)(A, q, y, lam, w0, gap_tol)


_DIRECT: bool | None = None  # set by the first call of _lasso_gram


def _solve_block(Zc, y, w, lam, W, c, tol, max_iter):
    """Minimise the objective over centred working-set columns ``Zc`` (intercept ``c``).

    Accelerated majorise-minimise: at the extrapolated point the loss is bounded by its
    linearisation plus ``h/2 * (D'MD + S e'e)`` for steps ``D`` (coefficients) and ``e``
    (intercepts), ``M = Zc' diag(w) Zc``, ``S = sum(w)``; ``h = 1/2`` always holds (Böhning),
    and ``h`` follows the curvature actually met, backing off whenever the bound fails.
    Stops when no coefficient breaks the optimality conditions by more than ``tol * lam``.
    Returns the solution and the number of iterations.
    """
    S = float(w.sum())
    M = Zc.T @ (Zc * w[:, None])
    lasso = _GramLasso(M)
    gap_tol = max(min(CD_TOL, 1e-3 * tol * tol), 1e-15)
    xW, xc = W.copy(), c.copy()
    yW, yc = xW, xc
    eta_x = Zc @ xW + xc
    eta_y = eta_x
    F_x = _loss_residual(eta_x, y, w)[0] + lam * np.abs(xW).sum()
    momentum, h = 1.0, 0.5
    it = 0
    while it < max_iter:
        it += 1
        f_y, R = _loss_residual(eta_y, y, w)
        G = Zc.T @ R
        gc = R.sum(axis=0)
        viol = max(_violation(G, yW, lam).max(initial=0.0), np.abs(gc).max()) / lam
        if viol <= tol:
            xW, xc = yW, yc
            break
        while True:
            nW = lasso.solve(h, yW, G, lam, gap_tol)
            nc = yc - gc / (h * S)
            eta_n = Zc @ nW + nc
            f_n = _loss_residual(eta_n, y, w)[0]
            D, e = nW - yW, nc - yc
            linear = f_y + (G * D).sum() + gc @ e
            quad = 0.5 * ((D * (M @ D)).sum() + S * (e @ e))
            ratio = (f_n - linear) / (h * quad) if quad > 0 else 0.0  # curvature met / assumed
            if h >= 0.5 or ratio <= 1.0 + 1e-9:
                h_next = min(0.5, max(h * ratio * 1.25, 0.025))
                break
            h = min(0.5, h * ratio * 1.25)  # the bound failed: take a more cautious step
        F_n = f_n + lam * np.abs(nW).sum()
        following = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * momentum * momentum))
        beta = (momentum - 1.0) / following
        if F_n > F_x:  # restart the momentum when the objective went up
            beta, following = 0.0, 1.0
        yW = nW + beta * (nW - xW)
        yc = nc + beta * (nc - xc)
        eta_y = eta_n + beta * (eta_n - eta_x)
        xW, xc, eta_x, F_x, momentum, h = nW, nc, eta_n, F_n, following, h_next
    return xW, xc, it


def _merge_rows(Zws: sp.csr_matrix, y: np.ndarray, w: np.ndarray):
    """Distinct (row pattern, class) pairs of a 0/1 design: dense rows, classes, summed weights."""
    dense = Zws.toarray()
    packed = np.packbits(dense.astype(np.uint8), axis=1)
    key = np.ascontiguousarray(np.column_stack([packed, y.astype(np.uint8)]))
    key = key.view(np.dtype((np.void, key.shape[1]))).ravel()
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return dense[first], y[first], np.bincount(inverse.ravel(), weights=w)


def fit_l1_multinomial(
    data: Design,
    C: float,
    coef_init: np.ndarray | None = None,
    intercept_init: np.ndarray | None = None,
    *,
    tol: float = 1e-2,
    max_iter: int = 1000,
    max_rounds: int = 30,
    grow: int = 10,
) -> Solution:
    """Minimise the L1 multinomial objective at ``C``, warm-started from ``coef_init``.

    ``tol`` bounds the largest break of the optimality conditions relative to the penalty
    ``1/C`` (``|gradient| <= (1 + tol)/C`` for every zero coefficient).  Each round adds at
    most ``max(grow, n_nonzero)`` of the worst-breaking columns to the working set.  Rows are
    merged only when the design is 0/1 with fewer than 256 classes (one-hot data).
    """
    if not C > 0:
        raise ValueError(f"C must be strictly positive, got {C}")
    if not tol > 0:
        raise ValueError(f"tol must be strictly positive, got {tol}")
    d, K = data.Z.shape[1], data.n_classes
    W = np.zeros((d, K)) if coef_init is None else np.array(coef_init, dtype=np.float64)
    b = (
        data.null_intercept.copy()
        if intercept_init is None
        else np.array(intercept_init, dtype=np.float64)
    )
    if W.shape != (d, K) or b.shape != (K,):
        raise ValueError(f"coef_init must have shape {(d, K)} and intercept_init {(K,)}")
    with _blas().limit(limits=1, user_api="blas"):
        return _fit(data, 1.0 / C, W, b, tol, max_iter, max_rounds, grow)


@functools.cache
def _blas() -> ThreadpoolController:
    """The process's thread pools, found once (looking them up costs milliseconds a fit)."""
    return ThreadpoolController()


def _fit(data, lam, W, b, tol, max_iter, max_rounds, grow) -> Solution:
    """The working-set loop of :func:`fit_l1_multinomial`."""
    d, K = W.shape
    binary = K < 256 and bool(np.all(data.Z.data == 1.0))
    n_iter = 0
    rounds = 0
    for rounds in range(1, max_rounds + 1):
        _, R = _loss_residual(np.asarray(data.Z @ W) + b, data.y, data.w)
        gc = R.sum(axis=0)
        G = np.asarray(data.ZT @ R) - np.outer(data.mean, gc)  # gradient in centred columns
        active = np.abs(W).max(axis=1) > 0
        worst = _violation(G, W, lam).max(axis=1)
        off = np.flatnonzero(~active & (worst > tol * lam))
        if off.size == 0 and (
            rounds > 1 or (worst.max(initial=0.0) <= tol * lam and np.abs(gc).max() <= tol * lam)
        ):
            break  # the last round solved the working set; nothing outside it is broken
        off = off[np.argsort(-worst[off], kind="stable")][: max(grow, int(active.sum()))]
        ws = np.union1d(np.flatnonzero(active), off)
        if ws.size == 0:  # nothing can enter: only the intercept is left to fit
            b = data.null_intercept.copy()
            break
        mean = data.mean[ws]
        if binary:
            rows, y, w = _merge_rows(data.Z[:, ws], data.y, data.w)
        else:
            rows, y, w = data.Z[:, ws].toarray(), data.y, data.w
        Wws, c, used = _solve_block(rows - mean, y, w, lam, W[ws], b + mean @ W[ws], tol, max_iter)
        n_iter += used
        W = np.zeros((d, K))
        W[ws] = Wws
        b = c - mean @ Wws
    return Solution(W, b, n_iter, rounds)


def objective(data: Design, C: float, coef: np.ndarray, intercept: np.ndarray) -> float:
    """The penalised objective at ``(coef, intercept)`` (to compare solvers)."""
    loss, _ = _loss_residual(np.asarray(data.Z @ coef) + intercept, data.y, data.w)
    return loss + np.abs(coef).sum() / C
