"""The summary numbers of many designs with any shunt circuit at once (rule or manual tuning).

:func:`batch_circuit_summary` is :func:`~vibring_core.study.summarise_circuit` for arrays of
designs. The ring of Table 10 steps 2-5 broadcasts already (:func:`~vibring_core.study.
tune_ring`); the circuit values of the rules broadcast (:func:`~vibring_core.circuit.
rule_values`); ``FT``, ``|P_L|/2``, ``|V|`` and the stack force are ratios of polynomials in
``ω`` whose coefficients broadcast too (:func:`~vibring_core.circuit.circuit_polynomials`).
:func:`rational_peaks` is :func:`~vibring_core.peaks.rational_peak` run on all designs together:
the same 512-point bracket, the same two largest interior maxima and band-edge candidates (a
resonant shunt splits the mode in two peaks of near-equal height), the same Newton iteration.
The ring loss factor's peak is :func:`~vibring_core.peaks.refine_maxima` with one row per
design. Where Newton does not settle a candidate, the one-design path's zoom runs on those
brackets together, so every number equals :func:`~vibring_core.study.compute_spectra`'s; an
undamped mode (a manual circuit without damping) is left to the one-design path, whose error
says so.

Optimal tuning (a Nelder-Mead search per design, :mod:`vibring_core.tuning`) is not batched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import cage, driveline, stack
from .circuit import Circuit, circuit_polynomials, real_stiffness_zero, rule_values
from .shunt import negative_capacitance_limit, shunt_impedance
from .batch import batch_ring, newton_maxima, summary_metrics
from .peaks import (COARSE_POINTS, MAX_STEPS, SPLIT_POINTS, ZOOM_POINTS, horner,
                    refine_maxima)
from .units import decibels

#: Designs evaluated together inside one chunk (each holds a few 512-point rows).
SUB_CHUNK = 1024
#: Tuning modes this path evaluates (optimal tuning runs design by design).
BATCHED_TUNINGS = ("rule", "manual")


def _grid(f_min, f_max, points):
    """The log grid of :func:`~vibring_core.peaks.rational_peak` for every design, shape
    ``(n, points)`` (one row broadcast when every design shares the band)."""
    n = f_min.shape[0]
    if np.all(f_min == f_min[0]) and np.all(f_max == f_max[0]):
        row = np.exp(np.linspace(math.log(f_min[0]), math.log(f_max[0]), points))
        row[0], row[-1] = f_min[0], f_max[0]
        return np.broadcast_to(row, (n, points))
    grid = np.exp(np.linspace(np.log(f_min), np.log(f_max), points, axis=1))
    grid[:, 0], grid[:, -1] = f_min, f_max
    return grid


def _divided(c, s):
    """``c/s`` for complex ``c`` and real ``s`` part by part, as Python divides one complex
    number by a float (numpy multiplies by ``1/s``, an ulp away: near an undamped peak the
    ratio magnifies that)."""
    out = np.empty(c.shape, dtype=complex)
    out.real = c.real / s
    out.imag = c.imag / s
    return out


@dataclass(frozen=True)
class Coarse:
    """The bracketing samples shared by the ratios of one denominator: the denominator scaled
    to order one (``D/s``; a numerator goes with ``N/s²``), the grid [Hz], ``u`` on it and
    ``|D/s|²`` there."""

    denominator: list
    s: np.ndarray
    scale: np.ndarray
    grid: np.ndarray
    u: np.ndarray
    dmag2: np.ndarray


def coarse_samples(denominator, scale, f_min, f_max, points: int = COARSE_POINTS) -> Coarse:
    """:class:`Coarse` for many designs (coefficients and ``scale`` of shape ``(n,)``)."""
    n = scale.shape[0]
    den = [np.broadcast_to(np.asarray(c, dtype=complex), (n,)) for c in denominator]
    # As the one-design path: N/|D|² is unchanged by D → D/s, N → N/s² (order one).
    s = np.max(np.abs(np.stack(den)), axis=0)
    s = np.where(s > 0.0, s, 1.0)
    den = [_divided(c, s) for c in den]
    grid = _grid(f_min, f_max, points)
    u = scale[:, None] * grid
    re = im = 0.0  # |D(u)|² by two real Horner schemes (u is real)
    for c in reversed(den):
        re = re * u + c.real[:, None]
        im = im * u + c.imag[:, None]
    return Coarse(den, s, scale, grid, u, re * re + im * im)


def _zoom(numerator, denominator, scale, low, high, f, v):
    """The one-design path's zoom (:func:`~vibring_core.peaks.rational_peak`) on the brackets
    where Newton did not settle, all at once: :data:`~vibring_core.peaks.MAX_STEPS` samplings
    of :data:`~vibring_core.peaks.ZOOM_POINTS` points, each around the best sample so far."""
    idx = np.arange(f.size)
    num = [c[:, None] for c in numerator]
    den = [c[:, None] for c in denominator]
    for _ in range(MAX_STEPS):
        # math.log, as the one-design path (np.log may differ by an ulp): few brackets get here
        log_lo = np.array([math.log(x) for x in low])
        log_hi = np.array([math.log(x) for x in high])
        zoom = np.exp(np.linspace(log_lo, log_hi, ZOOM_POINTS, axis=1))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            d = horner(den, scale[:, None] * zoom)
            rz = horner(num, scale[:, None] * zoom) / (d.real * d.real + d.imag * d.imag)
        rz = np.where(np.isfinite(rz), rz, -np.inf)
        j = rz.argmax(axis=1)
        better = rz[idx, j] > v
        f = np.where(better, zoom[idx, j], f)
        v = np.where(better, rz[idx, j], v)
        low = zoom[idx, np.maximum(j - 1, 0)]
        high = zoom[idx, np.minimum(j + 1, ZOOM_POINTS - 1)]
    return f, v


def _newton_peak(num, den, scale, start, low, high):
    """Newton (:func:`~vibring_core.batch.newton_maxima`) from ``start`` within ``[low, high]``
    [Hz] for every design (NaN starts: none): where it lands [Hz], the ratio there, and
    whether it settled on a finite value."""
    x, done = newton_maxima(num, den, scale * start, scale * low, scale * high)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = horner(den, x)
        magnitude = d.real * d.real + d.imag * d.imag
        value = horner(num, x) / magnitude
        f = x / scale
    return f, value, done & (magnitude > 0.0)


def _split_starts(num, den, scale, grid, k, present):
    """:func:`~vibring_core.peaks.split_starts` for every design at once: ``(start, low,
    high)`` arrays [Hz] of the two largest local maxima of the ratio sampled on
    :data:`~vibring_core.peaks.SPLIT_POINTS` points over the two coarse cells either side of
    cell ``k`` (NaN starts where absent)."""
    n, last = grid.shape[0], grid.shape[1] - 1
    idx = np.arange(n)
    lo, hi = grid[idx, np.maximum(k - 2, 0)], grid[idx, np.minimum(k + 2, last)]
    t = np.linspace(0.0, 1.0, SPLIT_POINTS)
    zoom = np.exp(np.log(lo)[:, None] + (np.log(hi) - np.log(lo))[:, None] * t)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = horner([c[:, None] for c in den], scale[:, None] * zoom)
        rz = horner([c[:, None] for c in num], scale[:, None] * zoom) / (
            d.real * d.real + d.imag * d.imag)
    rz = np.where(np.isfinite(rz), rz, -np.inf)
    inner = rz[:, 1:-1]
    local = (inner >= rz[:, :-2]) & (inner >= rz[:, 2:])
    ranked = np.where(local, inner, -np.inf)
    # The largest sampled maxima, up to two, as the one-design path takes them: with one only
    # (two peaks closer than the samples), Newton from it may find the higher of the two
    # where Newton from the coarse vertex finds the lower (hypothesis: κ = 0.001, resonant).
    have = present & (local.sum(axis=1) >= 1)
    two = present & (local.sum(axis=1) >= 2)
    out = []
    for shown in (have, two):
        j = ranked.argmax(axis=1)
        ranked[idx, j] = -np.inf
        out.append((np.where(shown, zoom[idx, j + 1], np.nan), zoom[idx, j], zoom[idx, j + 2]))
    return out


def rational_peaks(numerator, coarse: Coarse, split: bool = False):
    """Largest ``N(u)/|D(u)|²`` over ``u = scale·f``, ``f`` in ``[f_min, f_max]`` [Hz], for many
    designs: :func:`~vibring_core.peaks.rational_peak` vectorised (the same candidates, Newton
    and, where Newton does not settle, zoom).

    Parameters
    ----------
    numerator : sequence of ndarray
        Coefficients of ``N`` (ascending powers, real), each of shape ``(n,)``.
    coarse : Coarse
        :func:`coarse_samples` of the denominator.

    Returns
    -------
    frequency, value : ndarray
        Where the maximum is [Hz] and its value.
    """
    c = coarse
    n = c.scale.shape[0]
    num = [np.broadcast_to(np.asarray(x, dtype=float), (n,)) / c.s / c.s for x in numerator]
    grid, den, scale = c.grid, c.denominator, c.scale
    numerator_u = 0.0
    for x in reversed(num):
        numerator_u = numerator_u * c.u + x[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rows = numerator_u / c.dmag2
    rows = np.where(np.isnan(rows), -np.inf, rows)
    idx = np.arange(n)
    last = grid.shape[1] - 1
    best_f = grid[:, 0].copy()
    best_v = rows[:, 0].copy()
    take = rows[:, -1] > best_v
    best_f = np.where(take, grid[:, -1], best_f)
    best_v = np.where(take, rows[:, -1], best_v)
    # Candidate cells: the two largest interior local maxima, then the edge cells whose edge
    # sample is a local maximum, in the one-design path's order.
    inner = rows[:, 1:-1]
    peak = (inner >= rows[:, :-2]) & (inner >= rows[:, 2:])
    ranked = np.where(peak, inner, -np.inf)
    k1 = ranked.argmax(axis=1)
    has1 = peak[idx, k1]
    ranked[idx, k1] = -np.inf
    k2 = ranked.argmax(axis=1)
    has2 = has1 & peak[idx, k2] & (k2 != k1)
    candidates = [(k1 + 1, has1), (k2 + 1, has2),
                  (np.zeros(n, dtype=int), rows[:, 0] >= rows[:, 1]),
                  (np.full(n, last), rows[:, last] >= rows[:, last - 1])]
    for k, present in candidates:
        if not present.any():
            continue
        lo_i, hi_i = np.maximum(k - 1, 0), np.minimum(k + 1, last)
        low, high = grid[idx, lo_i], grid[idx, hi_i]
        edge = (k == 0) | (k == last)
        y0, y1, y2 = rows[idx, lo_i], rows[idx, k], rows[idx, hi_i]
        x0, x1, x2 = np.log(low), np.log(grid[idx, k]), np.log(high)
        h = x1 - x0
        curvature = y0 - 2.0 * y1 + y2
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = x1 + 0.5 * (y0 - y2) / curvature * h
            has_vertex = ((curvature < 0.0) & (y1 > 0.0) & (np.abs((x2 - x1) - h) <= 1e-9 * h)
                          & np.isfinite(y1))
        start = np.where(edge, np.sqrt(low * high),
                         np.where(has_vertex, np.exp(np.where(has_vertex, vertex, 0.0)),
                                  grid[idx, k]))
        f, value, ok = _newton_peak(num, den, scale, np.where(present, start, np.nan), low,
                                    high)
        if split:  # a resonant shunt's split peaks in neighbouring cells (peaks.split_starts)
            for start2, low2, high2 in _split_starts(num, den, scale, grid, k,
                                                     present & ~edge):
                if not np.isfinite(start2).any():
                    break
                f2, value2, ok2 = _newton_peak(num, den, scale, start2, low2, high2)
                take = ok2 & (~ok | (value2 > value))
                f = np.where(take, f2, f)
                value = np.where(take, value2, value)
                ok = ok | ok2
        again = np.flatnonzero(present & ~ok)
        if again.size:
            sub = lambda a: a[again]  # noqa: E731
            f[again], value[again] = _zoom([sub(a) for a in num], [sub(a) for a in den],
                                           sub(scale), sub(low), sub(high),
                                           sub(grid[idx, k]), sub(y1))
        better = present & (value > best_v)
        best_f = np.where(better, f, best_f)
        best_v = np.where(better, value, best_v)
    return best_f, best_v


def batch_circuit(values: dict, t, n: int) -> Circuit:
    """The circuit of every design (its values arrays of shape ``(n,)``): the rules' values on
    each design's ring, or the manual values given."""
    shunt, tuning = values["shunt"], values["shunt_tuning"]
    capacitance = np.broadcast_to(np.asarray(values["capacitance"], dtype=float), (n,))
    r, ell, cn, k = rule_values(shunt, t, capacitance)
    if tuning == "manual":
        given = lambda name: np.broadcast_to(  # noqa: E731
            np.asarray(values[name], dtype=float), (n,))
        r = given("resistance")
        ell = given("inductance") if shunt == "resonant" else None
        cn = given("negative_capacitance") if shunt == "negative_capacitance" else None
    full = lambda x: None if x is None else np.broadcast_to(x, (n,))  # noqa: E731
    return Circuit(shunt, tuning, full(r), full(ell), full(cn), full(k))


def _ring_loss_peaks(t, capacitance, circuit: Circuit, f_min, f_max, n):
    """:func:`~vibring_core.study.circuit_ring_loss_peak` of every design: one row of
    :func:`~vibring_core.peaks.refine_maxima` per design (per band, when bands differ)."""
    f_loss, v_loss = np.empty(n), np.empty(n)
    col = lambda x: np.broadcast_to(x, (n,))  # noqa: E731
    kappa, k_cage, k_sc, g = col(t.kappa), col(t.k_cage), col(t.k_sc), col(t.g)
    part = lambda x, i: None if x is None else x[i]  # noqa: E731
    bands = np.stack([f_min, f_max], axis=1)
    for band in np.unique(bands, axis=0):
        members = np.flatnonzero((bands == band).all(axis=1))

        def evaluate(f, which, members=members):
            i = members[np.asarray(which)][:, None]
            z = shunt_impedance(circuit.shunt, f, circuit.resistance[i],
                                part(circuit.inductance, i),
                                part(circuit.negative_capacitance, i))
            h = stack.stiffness_factor(kappa[i], f, capacitance[i], z)
            k_ring = cage.ring_complex_stiffness(k_cage[i], k_sc[i] * h, g[i])
            return k_ring.imag / k_ring.real

        found = refine_maxima(evaluate, float(band[0]), float(band[1]), members.size)
        f_loss[members], v_loss[members] = found
    return f_loss, v_loss


def batch_circuit_summary(values: dict) -> tuple[dict, np.ndarray]:
    """Summary numbers of many designs with the circuit ``values["shunt"]`` tuned by
    ``values["shunt_tuning"]`` (rule or manual), vectorised.

    Parameters
    ----------
    values : dict
        Every design input as an array of shape ``(n,)`` (or a scalar), SI units, validated.

    Returns
    -------
    metrics, settled : dict of ndarray, ndarray of bool
        The fields of :class:`~vibring_core.study.Summary` the circuit has (NaN where the
        one-design summary says ``None``), plus the inputs the checks need; ``settled`` is
        False where the one-design path must decide (an undamped mode: it says so).
    """
    v = values
    n, arr, t = batch_ring(values)
    col = lambda x: np.broadcast_to(x, (n,))  # noqa: E731
    capacitance, f_in = arr["capacitance"], arr["f_in"]
    f_min, f_max = arr["f_min"], arr["f_max"]
    circuit = batch_circuit(v, t, n)
    polys = circuit_polynomials(t, capacitance, circuit, f_in)
    coarse = coarse_samples(polys.den, col(polys.scale), f_min, f_max)
    (f_ft, v_ft2), (f_pw, v_pw), (f_v, v_v2), (f_fo, v_fo2) = (
        rational_peaks(num, coarse, split=circuit.shunt == "resonant")
        for num in (polys.ft_num, polys.power_num, polys.voltage_num, polys.force_num))
    finite = ((0.0 <= v_ft2) & (v_ft2 < np.inf) & (0.0 <= v_pw) & (v_pw < np.inf)
              & (0.0 <= v_v2) & (v_v2 < np.inf))
    v_ft = np.sqrt(np.maximum(v_ft2, 0.0))
    with np.errstate(divide="ignore"):
        peak_db = np.where((v_ft > 0.0) & np.isfinite(v_ft), decibels(v_ft), np.nan)
    f_loss, v_loss = _ring_loss_peaks(t, capacitance, circuit, f_min, f_max, n)
    # Where Re k~_vr reaches zero the loss factor is unbounded: NaN (the one-design None),
    # stated at that frequency.
    zero = np.broadcast_to(real_stiffness_zero(t, capacitance, circuit, (f_min, f_max)), (n,))
    crosses = np.isfinite(zero)
    f_loss, v_loss = np.where(crosses, zero, f_loss), np.where(crosses, np.nan, v_loss)
    baseline, f_b = driveline.baseline_peaks(arr["f_nb"], arr["eta_b"], col(t.m_s), arr["k_b"],
                                             f_min, f_max)
    f_n = col(t.f_n)

    def ring_at(f):
        h = stack.stiffness_factor(col(t.kappa), f, capacitance, circuit.impedance(f))
        return cage.ring_complex_stiffness(col(t.k_cage), col(t.k_sc) * h, col(t.g))

    k_ring_n = ring_at(f_n)
    with np.errstate(divide="ignore", invalid="ignore"):  # judged for a resistor only
        k_ring_peak = ring_at(f_ft)
        loss_at_peak = k_ring_peak.imag / k_ring_peak.real
    metrics = {
        **summary_metrics((peak_db, f_ft), (baseline, f_b), (v_loss, f_loss), (v_pw, f_pw),
                          (np.sqrt(np.maximum(v_v2, 0.0)), f_v), f_in * v_ft,
                          np.abs(1.0 - col(t.k_cage) / k_ring_n)),
        "shunt_resistance_ohm": np.array(circuit.resistance, dtype=float),
        **({"shunt_inductance_h": np.array(circuit.inductance, dtype=float)}
           if circuit.inductance is not None else {}),
        **({"shunt_negative_capacitance_f": np.array(circuit.negative_capacitance,
                                                     dtype=float)}
           if circuit.negative_capacitance is not None else {}),
        "modal_coupling": np.array(circuit.modal_coupling, dtype=float),
        "ring_stiffness_zero_hz": np.array(zero, dtype=float),
        # for the checks
        "f_n_target_hz": f_n,
        "k_vr_n_n_per_m": col(t.k_vr_n),
        "k_vr_built_n_per_m": k_ring_n.real,
        "stack_k_sc_n_per_m": col(t.k_sc if t.stack_k_sc is None else t.stack_k_sc),
        **({"negative_capacitance_limit": negative_capacitance_limit(
            col(t.kappa), col(t.k_sc), col(t.k_cage), col(t.g))}
           if circuit.negative_capacitance is not None else {}),
        "peak_stack_force_n": np.sqrt(np.maximum(v_fo2, 0.0)),
        "ring_loss_factor_at_peak_ft": loss_at_peak,
    }
    return metrics, finite
