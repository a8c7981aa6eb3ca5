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
    brackets, fallback = {}, {}
    for i, row in enumerate(rows):
        k = int(np.argmax(row))
        full = (math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, last)]))
        brackets[i] = _narrowed(full, grid, row, k) if 0 < k < last else full
        if brackets[i] is not full:
            fallback[i] = full
    f_best = [0.0] * count
    v_best = [0.0] * count
    pending = everything
    for step in range(MAX_STEPS):
        ends = np.array([brackets[i] for i in pending])
        values = evaluate(np.exp(ends[:, :1] + (ends[:, 1:] - ends[:, :1]) * _ZOOM), pending)
        best = values.argmax(axis=1).tolist()
        values = values.tolist()
        still = []
        for r, i in enumerate(pending):
            ys, j = values[r], best[r]
            left, right = brackets[i]
            if i in fallback and not 0 < j < ZOOM_POINTS - 1:
                # The narrowed bracket missed the peak: search the whole coarse bracket.
                brackets[i] = fallback.pop(i)
                still.append(i)
                continue
            fallback.pop(i, None)
            h = (right - left) / (ZOOM_POINTS - 1)
            x_j = left + j * h
            if 0 < j < ZOOM_POINTS - 1:
                y0, y1, y2 = ys[j - 1], ys[j], ys[j + 1]
                curvature = y0 - 2.0 * y1 + y2
            else:
                curvature = 0.0
            if not curvature < 0.0:  # an edge maximum, or flat to rounding: take the sample
                f_best[i], v_best[i] = min(max(math.exp(x_j), f_min), f_max), ys[j]
                continue
            shift = 0.5 * (y0 - y2) / curvature  # vertex offset in units of h, |shift| <= 1/2
            # exp(log f) may land an ulp outside the band: clamp in f itself
            f_best[i] = min(max(math.exp(x_j + shift * h), f_min), f_max)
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


def coarse_vertex(grid: np.ndarray, row: np.ndarray, k: int
                  ) -> tuple[float, float, float] | None:
    """Vertex of the parabola in ``log f`` through samples ``k−1, k, k+1`` of ``row``.

    Returns ``(log f of the vertex, peak width in log f, sample spacing h in log f)``, the width
    from ``y'' = −y/w²`` (a resonance); ``None`` when the samples are not evenly spaced in
    ``log f`` or not peaked.
    """
    x0, x1, x2 = math.log(grid[k - 1]), math.log(grid[k]), math.log(grid[k + 1])
    h = x1 - x0
    y0, y1, y2 = float(row[k - 1]), float(row[k]), float(row[k + 1])
    curvature = y0 - 2.0 * y1 + y2
    if not (curvature < 0.0 and y1 > 0.0) or abs((x2 - x1) - h) > 1e-9 * h:
        return None
    return x1 + 0.5 * (y0 - y2) / curvature * h, math.sqrt(y1 / -curvature) * h, h


def _narrowed(full: tuple[float, float], grid: np.ndarray, row: np.ndarray, k: int
              ) -> tuple[float, float]:
    """A bracket around the :func:`coarse_vertex` of samples ``k−1, k, k+1``.

    The vertex of a parabola through samples ``h`` apart misses a resonance peak of width
    ``w`` by at most ~0.11 ``h²/w`` (measured over the study's designs and grids of 512 to
    2001 points); ``±h²/(2w)`` is searched (at least ``±h/64``), so that the first dense step
    is usually fine enough to finish. A peak outside it is caught by the caller
    (the best sample falls on the bracket's edge) and the whole coarse bracket is searched.
    ``full`` is returned when the samples are not evenly spaced in ``log f`` or not peaked.
    """
    found = coarse_vertex(grid, row, k)
    if found is None:
        return full
    vertex, width, h = found
    half = min(h, max(0.5 * h * h / width, h / 64.0))
    return (max(vertex - half, full[0]), min(vertex + half, full[1]))


def horner(coefficients: Sequence[float], x: float) -> float:
    """``Σ c_n x^n`` (ascending coefficients)."""
    out = 0.0
    for c in reversed(coefficients):
        out = out * x + c
    return out


def with_derivatives(coefficients, x):
    """``p(x), p'(x), p''(x)`` of a polynomial (ascending coefficients, real or complex), by
    Horner's scheme; ``x`` and the coefficients may be arrays of one shape (many
    polynomials at once)."""
    p = dp = ddp = 0.0
    for c in reversed(coefficients):
        ddp = ddp * x + 2.0 * dp
        dp = dp * x + p
        p = p * x + c
    return p, dp, ddp


def ratio_newton_step(numerator_derivatives, denominator_derivatives):
    """One Newton step towards a stationary point of ``N/|C|²``: ``(slope, step)`` from
    ``N, N', N''`` and ``C, C', C''`` (scalars or arrays); a maximum needs ``slope < 0``.

    ``|C|²' = 2 Re(C̄C')`` and ``|C|²'' = 2 (|C'|² + Re(C̄C''))``; ``(N/D)' = (N'D − ND')/D²``
    and at its zero ``(N/D)''`` has the sign of ``N''D − ND''``.
    """
    n, dn, ddn = numerator_derivatives
    c, dc, ddc = denominator_derivatives
    d = c.real * c.real + c.imag * c.imag
    dd = 2.0 * (c.real * dc.real + c.imag * dc.imag)
    ddd = 2.0 * (dc.real * dc.real + dc.imag * dc.imag + c.real * ddc.real + c.imag * ddc.imag)
    slope = ddn * d - n * ddd
    if np.ndim(slope) == 0:  # one polynomial: no step where there is no maximum
        return slope, ((dn * d - n * dd) / slope if slope < 0.0 else math.nan)
    with np.errstate(divide="ignore", invalid="ignore"):  # the caller drops slope ≥ 0
        return slope, (dn * d - n * dd) / slope


def rational_maximum(numerator: Sequence[float], denominator: Sequence[complex], start: float,
                     low: float, high: float, max_steps: int = 40) -> float | None:
    """Local maximum of ``N(x) / |C(x)|²`` near ``start`` (``N`` real, ``C`` complex
    polynomials).

    Newton's method on the derivative of the ratio, started at ``start`` and kept inside
    ``[low, high]``, the coarse bracket of the maximum. ``|C|²`` and its derivatives are taken
    from ``C, C', C''`` (``|C|²' = 2 Re(C̄C')``, ``|C|²'' = 2 (|C'|² + Re(C̄C''))``), never from
    the expanded real polynomial, whose coefficients cancel near a lightly damped resonance.

    Parameters
    ----------
    numerator : sequence of float
        Coefficients of ``N``, ascending powers.
    denominator : sequence of complex
        Coefficients of ``C``, ascending powers.
    start, low, high : float
        First guess and the bracket, ``low <= start <= high``.
    max_steps : int
        Newton steps allowed.

    Returns
    -------
    float or None
        The maximum's abscissa, converged to rounding; ``None`` if Newton's method leaves the
        bracket, does not converge or heads for a minimum (the caller then searches
        numerically).
    """
    x, polish = start, False
    for _ in range(max_steps):
        slope, step = ratio_newton_step(with_derivatives(numerator, x),
                                        with_derivatives(denominator, x))
        if not slope < 0.0:
            return None
        x -= step
        if not low <= x <= high:
            return None
        if polish:  # one step after convergence: quadratic, so this one is at rounding level
            return x
        polish = abs(step) <= 1e-10 * abs(x)
    return None


def polynomial_product(a: Sequence[complex], b: Sequence[complex]) -> list[complex]:
    """Coefficients of ``a(x) b(x)`` (ascending)."""
    out = [0j] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        for j, bj in enumerate(b):
            out[i + j] += ai * bj
    return out


def squared_magnitude(coefficients: Sequence[complex]) -> list[float]:
    """Coefficients of ``|p(x)|²`` for real ``x`` (ascending, real): ``p(x) p̄(x)``; each
    coefficient a scalar or an array (many polynomials at once)."""
    return [c.real for c in polynomial_product(coefficients,
                                               [np.conj(c) for c in coefficients])]


#: With ``split``, each interior candidate is also sampled on this many points over the two
#: coarse cells either side of it, and Newton starts from the two largest local maxima there:
#: a resonant shunt's two split peaks can fall in neighbouring cells with no coarse sample in
#: the valley between them (κ 0.0439, resonant rule: 792.4 and 807.7 Hz, 2 % apart, where a
#: cell is 1.4 %), and Newton from the one coarse maximum finds only the nearer peak.
SPLIT_POINTS = 65


def split_starts(numerator, denominator, scale: float, low: float, high: float
                 ) -> list[tuple[float, float, float]]:
    """``(start, low, high)`` [Hz] around the two largest local maxima of the ratio sampled on
    :data:`SPLIT_POINTS` log points over ``[low, high]`` (:func:`rational_peak`'s ``split``)."""
    zoom = np.exp(np.linspace(math.log(low), math.log(high), SPLIT_POINTS))
    u = scale * zoom
    d = np.polynomial.polynomial.polyval(u, np.asarray(denominator, complex))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rz = np.polynomial.polynomial.polyval(u, np.asarray(numerator, float)) / (
            d.real**2 + d.imag**2)
    rz = np.where(np.isfinite(rz), rz, -np.inf)
    inner = rz[1:-1]
    local = np.flatnonzero((inner >= rz[:-2]) & (inner >= rz[2:])) + 1
    best = sorted(local.tolist(), key=lambda j: rz[j], reverse=True)[:2]
    return [(float(zoom[j]), float(zoom[j - 1]), float(zoom[j + 1])) for j in best]


def rational_peak(numerator: Sequence[float], denominator: Sequence[complex], scale: float,
                  f_min: float, f_max: float, points: int = COARSE_POINTS,
                  split: bool = False) -> tuple[float, float]:
    """Largest ``N(u)/|D(u)|²`` over ``u = scale·f``, ``f`` in ``[f_min, f_max]`` [Hz].

    The ratio is sampled on a log grid of ``points``; the two largest interior local maxima
    (a resonant shunt splits the mode in two peaks of near-equal height) and both band edges
    are candidates; each interior one is settled by :func:`rational_maximum` (Newton on the
    ratio's derivative), or, where that fails (a numerically undamped peak), by zooming on its
    bracket. Returns ``(frequency [Hz], value)`` of the largest. With ``split`` (a resonant
    shunt), Newton also starts from :func:`split_starts` around each interior candidate.
    """
    # N/|D|² is unchanged by D → D/s, N → N/s²: scale both to order one (extreme stiffnesses
    # would overflow the squares otherwise).
    s = max(abs(c) for c in denominator) or 1.0
    denominator = [c / s for c in denominator]
    numerator = [c / s / s for c in numerator]
    grid = np.exp(np.linspace(math.log(f_min), math.log(f_max), points))
    grid[0], grid[-1] = f_min, f_max
    u = scale * grid
    num = np.polynomial.polynomial.polyval(u, np.asarray(numerator, dtype=float))
    den = np.polynomial.polynomial.polyval(u, np.asarray(denominator, dtype=complex))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        row = num / (den.real**2 + den.imag**2)
    row = np.where(np.isnan(row), -np.inf, row)
    best = (float(grid[0]), float(row[0]))
    if row[-1] > best[1]:
        best = (float(grid[-1]), float(row[-1]))
    inner = row[1:-1]
    peaks = np.flatnonzero((inner >= row[:-2]) & (inner >= row[2:])) + 1
    last = points - 1
    # Each candidate bracket: the two largest interior maxima's cells, and an edge cell whose
    # edge sample is a local maximum (a peak just inside the band hides there).
    cells = [(k, grid[k - 1], grid[k + 1]) for k in
             sorted(peaks.tolist(), key=lambda i: row[i], reverse=True)[:2]]
    if row[0] >= row[1]:
        cells.append((0, grid[0], grid[1]))
    if row[last] >= row[last - 1]:
        cells.append((last, grid[last - 1], grid[last]))
    for k, low, high in cells:
        vertex = (coarse_vertex(grid, row, k) if 0 < k < last and math.isfinite(row[k])
                  else None)
        start = (math.sqrt(low * high) if k in (0, last) else
                 grid[k] if vertex is None else math.exp(vertex[0]))
        starts = [(start, low, high)]
        if split and 0 < k < last:
            starts += split_starts(numerator, denominator, scale, grid[max(k - 2, 0)],
                                   grid[min(k + 2, last)])
        f = v = None
        for first, bottom, top in starts:
            x = rational_maximum(numerator, denominator, scale * first, scale * bottom,
                                 scale * top)
            if x is None:
                continue
            d = horner(denominator, x)
            magnitude = d.real * d.real + d.imag * d.imag
            if magnitude > 0.0 and (v is None or horner(numerator, x) / magnitude > v):
                f, v = x / scale, horner(numerator, x) / magnitude
        if v is None:  # zoom on the bracket until the samples resolve the peak (or, numerically
            # undamped, bound it: the samples never land on the pole itself)
            f, v = float(grid[k]), float(row[k])
            for _ in range(MAX_STEPS):
                zoom = np.exp(np.linspace(math.log(low), math.log(high), ZOOM_POINTS))
                uz = scale * zoom
                dz = np.polynomial.polynomial.polyval(uz, np.asarray(denominator, complex))
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    rz = (np.polynomial.polynomial.polyval(uz, np.asarray(numerator, float))
                          / (dz.real**2 + dz.imag**2))
                rz = np.where(np.isfinite(rz), rz, -np.inf)
                j = int(np.argmax(rz))
                if rz[j] > v:
                    f, v = float(zoom[j]), float(rz[j])
                low, high = zoom[max(j - 1, 0)], zoom[min(j + 1, ZOOM_POINTS - 1)]
        if v > best[1]:
            best = (f, v)
    return best
