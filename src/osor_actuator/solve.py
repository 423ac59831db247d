"""A bracketed scalar root finder vectorised over arrays: Chandrupatla's method.

Like Brent's method it combines inverse quadratic interpolation with bisection and never leaves
the bracket, but its step rule is branch free, so every element of an array advances together
(T. R. Chandrupatla, Adv. Eng. Software 28, 1997; as in Scherer, *Computational Physics*).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

MAX_ITERATIONS = 100


def bracketed_root(
    function: Callable[[np.ndarray], np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
    f_low: np.ndarray,
    f_high: np.ndarray,
    *,
    xtol: float,
) -> np.ndarray:
    """Roots of ``function`` in [low, high] elementwise (elements without a sign change: the better end).

    ``function`` is always called with an array of the full shape, so it may vectorise freely.
    """
    a, b = np.array(high, dtype=np.float64), np.array(low, dtype=np.float64)
    fa, fb = np.array(f_high, dtype=np.float64), np.array(f_low, dtype=np.float64)
    c, fc = a.copy(), fa.copy()
    t = np.full(a.shape, 0.5)
    done = np.sign(fa) == np.sign(fb)
    best = np.where(np.abs(fa) < np.abs(fb), a, b)
    for _ in range(MAX_ITERATIONS):
        if done.all():
            break
        xt = a + t * (b - a)
        ft = function(xt)
        same = np.sign(ft) == np.sign(fa)
        c, fc, b, fb = np.where(same, a, b), np.where(same, fa, fb), np.where(same, b, a), np.where(same, fb, fa)
        a, fa = np.where(done, a, xt), np.where(done, fa, ft)
        use_a = np.abs(fa) < np.abs(fb)
        xm, fm = np.where(use_a, a, b), np.where(use_a, fa, fb)
        best = np.where(done, best, xm)
        tolerance = 2 * np.finfo(float).eps * np.abs(xm) + xtol
        with np.errstate(divide="ignore", invalid="ignore"):
            tl = tolerance / np.abs(b - c)
            done |= (tl > 0.5) | (fm == 0)
            xi = (a - b) / (c - b)
            ph = (fa - fb) / (fc - fb)
            interpolate = (ph**2 < xi) & ((1 - ph) ** 2 < 1 - xi)
            t_iqi = fa / (fb - fa) * fc / (fb - fc) + (c - a) / (b - a) * fa / (fc - fa) * fb / (fc - fb)
        t = np.where(interpolate, t_iqi, 0.5)
        t = np.clip(t, tl, 1 - tl)
        t = np.where(np.isfinite(t), t, 0.5)
    return best
