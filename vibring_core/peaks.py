"""Locating spectral peaks beyond the plot grid.

Summary peaks must not depend on how many plot points were asked for (model-notes). Each
maximum is bracketed on a coarse sampling (the plot grid when it is fine enough, else an
internal grid), then the bracket is sampled densely and a parabola in ``log f`` through the
three best samples gives the peak. A peak gets further zoom steps until the sampling is fine
against its own width. All unfinished quantities share one vectorised evaluation per step; the
per-quantity bookkeeping is scalar Python, which is cheaper than numpy for a handful of rows.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

#: Points of the internal coarse grid over the band (used when no fine samples are given).
COARSE_POINTS = 512
#: Points of each dense local step, and the most steps taken.
ZOOM_POINTS = 33
MAX_STEPS = 8
#: Stop zooming when the sample spacing is below this fraction of the peak's width in log f.
RESOLUTION = 5e-4

_ZOOM = np.linspace(0.0, 1.0, ZOOM_POINTS)


def refine_maxima(evaluate: Callable[[np.ndarray, Sequence[int]], np.ndarray], f_min: float,
                  f_max: float, count: int,
                  coarse: tuple[np.ndarray, Sequence[np.ndarray]] | None = None
                  ) -> tuple[list[float], list[float]]:
    """Frequencies and values of the maxima of ``count`` spectra over ``[f_min, f_max]``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(f, which)``: ``f`` of shape ``(len(which), m)`` [Hz]; returns an array of the
        same shape whose row ``r`` is spectrum ``which[r]`` at the frequencies of row ``r``.
    f_min, f_max : float
        Search band [Hz]; a maximum at an edge stays at that edge.
    count : int
        Number of spectra.
    coarse : (frequency, rows), optional
        Samples already computed: ``frequency`` of shape ``(m,)`` spanning the band and
        ``rows``, ``count`` arrays of shape ``(m,)``. Only the bracket of each maximum comes
        from them, so the result is the same to rounding with or without them.

    Returns
    -------
    frequency, value : list of float
        Frequency [Hz] and value of each maximum (the vertex of the final parabola, or the
        sample at an edge).

    Notes
    -----
    Each spectrum is assumed unimodal within one coarse cell either side of its largest coarse
    sample, which holds for the resonant spectra of the study.
    """
    everything = list(range(count))
    if coarse is None:
        grid = np.exp(np.linspace(math.log(f_min), math.log(f_max), COARSE_POINTS))
        rows = evaluate(np.broadcast_to(grid, (count, COARSE_POINTS)), everything)
    else:
        grid, rows = coarse
    last = grid.size - 1
    brackets = {}
    for i, row in enumerate(rows):
        k = int(np.argmax(row))
        brackets[i] = (math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, last)]))
    f_best = [0.0] * count
    v_best = [0.0] * count
    pending = everything
    lo_edge, hi_edge = math.log(f_min), math.log(f_max)
    for step in range(MAX_STEPS):
        ends = np.array([brackets[i] for i in pending])
        logf = ends[:, :1] + (ends[:, 1:] - ends[:, :1]) * _ZOOM
        values = evaluate(np.exp(logf), pending).tolist()
        still = []
        for r, i in enumerate(pending):
            ys = values[r]
            j = max(range(ZOOM_POINTS), key=ys.__getitem__)
            left, right = brackets[i]
            h = (right - left) / (ZOOM_POINTS - 1)
            x_j = left + j * h
            if 0 < j < ZOOM_POINTS - 1:
                y0, y1, y2 = ys[j - 1], ys[j], ys[j + 1]
                curvature = y0 - 2.0 * y1 + y2
            else:
                curvature = 0.0
            if not curvature < 0.0:  # an edge maximum, or flat to rounding: take the sample
                f_best[i], v_best[i] = math.exp(x_j), ys[j]
                continue
            shift = 0.5 * (y0 - y2) / curvature  # vertex offset in units of h, |shift| <= 1/2
            f_best[i] = math.exp(min(max(x_j + shift * h, lo_edge), hi_edge))
            v_best[i] = max(y1 - 0.125 * (y0 - y2) ** 2 / curvature, y1)
            # Width of the peak in log f from y'' = -y/w² (a resonance), against the spacing.
            width = math.sqrt(abs(y1 / curvature)) * h
            if h >= RESOLUTION * width and step < MAX_STEPS - 1:
                brackets[i] = (x_j - h, x_j + h)
                still.append(i)
        if not still:
            break
        pending = still
    return f_best, v_best
