"""L-BFGS with a strong-Wolfe line search in NumPy: a port of ``torch.optim.LBFGS`` (one step with
``line_search_fn="strong_wolfe"``), iterate for iterate.

:func:`drinklib.robot.retarget.solve_trajectory` minimises a cost whose gradient is analytic
(:mod:`drinklib.robot.trajcost`); torch's optimiser only added per-iteration tensor overhead and,
on its first use, the import of ``torch._dynamo`` (seconds of the ``drinklib retarget`` start-up).
The algorithm and its constants are torch's (itself after minFunc): the two-loop recursion over
the last ``history_size`` pairs, the first step ``min(1, 1 / |g|_1) * lr``, the bracketing and
zoom phases with cubic interpolation, and the same stopping tests, so the result agrees with
torch's to rounding (``tests/test_robot_retarget.py``).
"""

from __future__ import annotations

import math

import numpy as np


def _cubic_interpolate(x1, f1, g1, x2, f2, g2, bounds=None) -> float:
    """Minimiser of the cubic through (x1, f1, g1) and (x2, f2, g2), clipped to ``bounds``."""
    lo, hi = bounds if bounds is not None else ((x1, x2) if x1 <= x2 else (x2, x1))
    d1 = g1 + g2 - 3 * (f1 - f2) / (x1 - x2)
    d2_square = d1**2 - g1 * g2
    if d2_square < 0:
        return (lo + hi) / 2.0
    d2 = math.sqrt(d2_square)
    if x1 <= x2:
        pos = x2 - (x2 - x1) * ((g2 + d2 - d1) / (g2 - g1 + 2 * d2))
    else:
        pos = x1 - (x1 - x2) * ((g1 + d2 - d1) / (g1 - g2 + 2 * d2))
    return min(max(pos, lo), hi)


def _bracket(obj, t, d, f, g, gtd, c1, c2, max_ls):
    """Line search, phase 1: grow the step until the minimum is bracketed (or Wolfe holds)."""
    f_new, g_new = obj(t)
    evals, gtd_new = 1, float(g_new @ d)
    t_prev, f_prev, g_prev, gtd_prev = 0.0, f, g, gtd
    it = 0
    while it < max_ls:
        if f_new > f + c1 * t * gtd or (it > 1 and f_new >= f_prev):
            return (
                [t_prev, t],
                [f_prev, f_new],
                [g_prev, g_new],
                [gtd_prev, gtd_new],
                False,
                it,
                evals,
            )
        if abs(gtd_new) <= -c2 * gtd:
            return [t], [f_new], [g_new], [gtd_new], True, it, evals
        if gtd_new >= 0:
            return (
                [t_prev, t],
                [f_prev, f_new],
                [g_prev, g_new],
                [gtd_prev, gtd_new],
                False,
                it,
                evals,
            )
        bounds = (t + 0.01 * (t - t_prev), t * 10)
        t_next = _cubic_interpolate(t_prev, f_prev, gtd_prev, t, f_new, gtd_new, bounds=bounds)
        t_prev, f_prev, g_prev, gtd_prev = t, f_new, g_new, gtd_new
        t = t_next
        f_new, g_new = obj(t)
        evals += 1
        gtd_new = float(g_new @ d)
        it += 1
    return [0.0, t], [f, f_new], [g, g_new], [gtd, gtd_new], False, it, evals


def _strong_wolfe(obj, t, d, f, g, gtd, c1=1e-4, c2=0.9, tolerance_change=1e-9, max_ls=25):
    """torch's ``_strong_wolfe``: (f, g, t, evaluations) at the accepted step."""
    d_norm = float(np.abs(d).max())
    br, br_f, br_g, br_gtd, done, it, evals = _bracket(obj, t, d, f, g, gtd, c1, c2, max_ls)
    insuf = False
    low, high = (0, 1) if br_f[0] <= br_f[-1] else (1, 0)
    while not done and it < max_ls:
        if abs(br[1] - br[0]) * d_norm < tolerance_change:
            break
        t = _cubic_interpolate(br[0], br_f[0], br_gtd[0], br[1], br_f[1], br_gtd[1])
        eps = 0.1 * (max(br) - min(br))
        if min(max(br) - t, t - min(br)) < eps:
            if insuf or t >= max(br) or t <= min(br):
                t = max(br) - eps if abs(t - max(br)) < abs(t - min(br)) else min(br) + eps
                insuf = False
            else:
                insuf = True
        else:
            insuf = False
        f_new, g_new = obj(t)
        evals += 1
        gtd_new = float(g_new @ d)
        it += 1
        if f_new > f + c1 * t * gtd or f_new >= br_f[low]:
            br[high], br_f[high], br_g[high], br_gtd[high] = t, f_new, g_new, gtd_new
            low, high = (0, 1) if br_f[0] <= br_f[1] else (1, 0)
        else:
            if abs(gtd_new) <= -c2 * gtd:
                done = True
            elif gtd_new * (br[high] - br[low]) >= 0:
                br[high], br_f[high], br_g[high], br_gtd[high] = (
                    br[low],
                    br_f[low],
                    br_g[low],
                    br_gtd[low],
                )
            br[low], br_f[low], br_g[low], br_gtd[low] = t, f_new, g_new, gtd_new
    return br_f[low], br_g[low], br[low], evals


def _direction(g, dirs, stps, ro, H_diag):
    """Two-loop recursion: the quasi-Newton descent direction at gradient ``g``."""
    q = -g
    al = [0.0] * len(dirs)
    for i in range(len(dirs) - 1, -1, -1):
        al[i] = float(stps[i] @ q) * ro[i]
        q = q - al[i] * dirs[i]
    r = q * H_diag
    for i in range(len(dirs)):
        be = float(dirs[i] @ r) * ro[i]
        r = r + (al[i] - be) * stps[i]
    return r


def minimize(
    fun,
    x0: np.ndarray,
    *,
    max_iter: int = 20,
    history_size: int = 100,
    tolerance_grad: float = 1e-7,
    tolerance_change: float = 1e-9,
    lr: float = 1.0,
) -> np.ndarray:
    """One ``torch.optim.LBFGS(..., line_search_fn="strong_wolfe").step``: minimise ``fun``
    (x -> (value, gradient), both float64, x of ``x0``'s shape) from ``x0``; returns x."""
    shape = np.shape(x0)
    x = np.asarray(x0, dtype=float).ravel().copy()

    def evaluate(x_eval):
        value, grad = fun(x_eval.reshape(shape))
        return float(value), np.asarray(grad, dtype=float).ravel()

    loss, g = evaluate(x)
    evals, max_eval = 1, max_iter * 5 // 4
    if np.abs(g).max() <= tolerance_grad:
        return x.reshape(shape)
    dirs, stps, ro, H_diag = [], [], [], 1.0
    d = t = g_prev = None
    for n_iter in range(1, max_iter + 1):
        if n_iter == 1:
            d = -g
        else:
            y, s = g - g_prev, d * t
            ys = float(y @ s)
            if ys > 1e-10:
                if len(dirs) == history_size:
                    dirs.pop(0), stps.pop(0), ro.pop(0)
                dirs.append(y), stps.append(s), ro.append(1.0 / ys)
                H_diag = ys / float(y @ y)
            d = _direction(g, dirs, stps, ro, H_diag)
        g_prev, prev_loss = g, loss
        t = min(1.0, 1.0 / float(np.abs(g).sum())) * lr if n_iter == 1 else lr
        gtd = float(g @ d)
        if gtd > -tolerance_change:
            break
        x_init = x

        def obj(step, x_init=x_init, d=d):
            return evaluate(x_init + step * d)

        loss, g, t, ls_evals = _strong_wolfe(obj, t, d, loss, g, gtd, max_ls=max_eval - evals)
        x = x_init + t * d
        evals += ls_evals
        if (
            n_iter == max_iter
            or evals >= max_eval
            or np.abs(g).max() <= tolerance_grad
            or np.abs(d * t).max() <= tolerance_change
            or abs(loss - prev_loss) < tolerance_change
        ):
            break
    return x.reshape(shape)
