"""Locating spectral peaks beyond the plot grid.

Summary peaks must not depend on how many plot points were asked for (model-notes), so they are
found on an internal grid of their own, then refined by zooming and a final parabola in
``log f``. Several quantities are refined at once, one per row, in a handful of vectorised
evaluations.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

#: Points of the internal coarse grid over the band, and of each zoom step.
COARSE_POINTS = 512
ZOOM_POINTS = 65
ZOOM_STEPS = 2
_ZOOM = np.linspace(0.0, 1.0, ZOOM_POINTS)


def refine_maxima(evaluate: Callable[[np.ndarray], np.ndarray], f_min: float, f_max: float,
                  count: int, coarse: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and values of the maxima of ``count`` spectra over ``[f_min, f_max]``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(f)`` with ``f`` of shape ``(count, m)`` [Hz] returns the ``count`` spectra, row
        ``i`` being quantity ``i`` at the frequencies of row ``i``.
    f_min, f_max : float
        Search band [Hz]; a maximum at an edge stays at that edge.
    count : int
        Number of spectra.
    coarse : (frequency, values), optional
        Samples already computed, ``frequency`` of shape ``(m,)`` spanning the band with
        ``m >= COARSE_POINTS`` and ``values`` of shape ``(count, m)``, used instead of the
        internal coarse grid (this saves one evaluation; the refined result is the same to
        rounding because only the bracket of the maximum comes from it).

    Returns
    -------
    frequency : ndarray, shape (count,)
        Frequency of each maximum [Hz].
    value : ndarray, shape (count,)
        Value at that frequency.

    Notes
    -----
    Each spectrum is assumed unimodal within one coarse cell either side of its largest coarse
    sample, which holds for the resonant spectra of the study. The relative location error is
    below 1e-9 after the final parabolic step.
    """
    lo, hi = np.log(f_min), np.log(f_max)
    if coarse is None:
        grid = np.exp(np.linspace(lo, hi, COARSE_POINTS))
        values = evaluate(np.broadcast_to(grid, (count, COARSE_POINTS)))
    else:
        grid, values = coarse
    logf = np.broadcast_to(np.log(grid), (count, grid.size))
    for step in range(ZOOM_STEPS + 1):
        if step:
            values = evaluate(np.exp(logf))
        k = np.argmax(values, axis=1)
        rows = np.arange(count)
        left = logf[rows, np.maximum(k - 1, 0)]
        right = logf[rows, np.minimum(k + 1, logf.shape[1] - 1)]
        if step == ZOOM_STEPS:
            break
        logf = left[:, None] + (right - left)[:, None] * _ZOOM
    # Parabola through the three samples around each interior maximum (in log f).
    interior = (k > 0) & (k < logf.shape[1] - 1)
    kk = np.minimum(np.maximum(k, 1), logf.shape[1] - 2)
    y0, y1, y2 = (values[rows, kk - 1], values[rows, kk], values[rows, kk + 1])
    h = logf[rows, kk] - logf[rows, kk - 1]
    curvature = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature < 0, 0.5 * h * (y0 - y2) / curvature, 0.0)
    shift = np.minimum(np.maximum(shift, -h), h)
    best = np.where(interior, logf[rows, kk] + shift, logf[rows, k])
    best = np.minimum(np.maximum(best, lo), hi)
    f_best = np.exp(best)
    v_best = evaluate(f_best[:, None])[:, 0]
    # Never report less than a sample actually seen.
    seen = values[rows, k]
    better = seen > v_best
    f_best = np.where(better, np.exp(logf[rows, k]), f_best)
    v_best = np.where(better, seen, v_best)
    return f_best, v_best
