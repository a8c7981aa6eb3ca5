"""The summary numbers of many designs at once (Table 10 steps 2-8, vectorised across designs).

:func:`batch_summary` is :func:`~vibring_core.study.summarise` for arrays of designs: the ring
tuning of steps 2-5 broadcasts already; the exact peaks of ``|FT|``, ``|P_L|/2`` and the stack
force are the stationary points of their rational forms in ``u = 2πf·RC``
(:func:`~vibring_core.study.response_polynomials`), found by one Newton iteration run on all
designs together from the vertex of a coarse sampling; the ring loss factor's and the
baseline's maxima are closed forms. Designs where Newton cannot settle (a maximum exactly at a
band edge is taken from the edge; a numerically undamped peak) are handed to the one-design
path, so every number equals :func:`~vibring_core.study.compute_spectra`'s.

Only the report's circuit (a resistor at R_L^max) is batched; other circuits (resonant,
negative capacitance, optimal or manual tuning) run design by design through the same API.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from . import cage, driveline, stack
from .peaks import COARSE_POINTS, ratio_newton_step, with_derivatives
from .study import tune_ring
from .units import TWO_PI, decibels

#: Coarse samples per design that bracket each peak (the peaks are single resonances).
BATCH_COARSE_POINTS = 48
NEWTON_STEPS = 40

#: The metrics of :func:`batch_summary`, named as the fields of :class:`~vibring_core.study.
#: Summary` (NaN where the one-design summary says ``None``).
METRICS = ("peak_ft_db", "peak_ft_frequency_hz", "baseline_peak_ft_db",
           "baseline_peak_ft_frequency_hz", "ft_reduction_db", "peak_ring_loss_factor",
           "peak_ring_loss_factor_frequency_hz", "peak_power_mean_w",
           "peak_power_mean_frequency_hz", "peak_radial_force_n", "force_transfer_ratio_at_fn",
           "peak_stack_voltage_v", "peak_stack_voltage_frequency_hz")


def _value(numerator, denominator, x):
    n = 0.0
    for c in reversed(numerator):
        n = n * x + c
    d = 0.0
    for c in reversed(denominator):
        d = d * x + c
    return n / (d.real * d.real + d.imag * d.imag)


def coarse_samples(denominator, scale, f_min, f_max, points: int = BATCH_COARSE_POINTS):
    """The log grid of every design over its band, ``u`` on it and ``|D(u)|²`` there (shared by
    the ratios with the same denominator)."""
    t = np.linspace(0.0, 1.0, points)
    n = scale.shape[0]
    if n > 1 and np.all(f_min == f_min[0]) and np.all(f_max == f_max[0]):
        # One band for every design (a map, a sweep of anything but the band): one grid.
        row = np.exp(np.log(f_min[0]) + (np.log(f_max[0]) - np.log(f_min[0])) * t)
        row[0], row[-1] = f_min[0], f_max[0]
        grid = np.broadcast_to(row, (n, points))
    else:
        log_lo, log_hi = np.log(f_min), np.log(f_max)
        grid = np.exp(log_lo[:, None] + (log_hi - log_lo)[:, None] * t)
        grid[:, 0], grid[:, -1] = f_min, f_max
    u = scale[:, None] * grid
    # |D(u)|² with the real and imaginary parts of the coefficients apart (u is real): two
    # real Horner schemes instead of a complex one.
    re = im = 0.0
    for c in reversed(denominator):
        c = np.asarray(c)
        re = re * u + c.real[:, None]
        im = im * u + c.imag[:, None]
    return grid, u, re * re + im * im


def newton_maxima(numerator, denominator, start, low, high, active=None):
    """:func:`~vibring_core.peaks.rational_maximum` on arrays: Newton on the derivative of
    ``N/|D|²`` from ``start``, kept inside ``[low, high]``, for every design at once (only
    the ``active`` ones; default: a finite start). Returns ``x`` and whether it settled (one
    polishing step after the step fell below 1e-10 of ``x``)."""
    x = start
    active = np.isfinite(x) if active is None else active
    done = np.zeros(x.shape, dtype=bool)
    polish = np.zeros(x.shape, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(NEWTON_STEPS):
            if not active.any():
                break
            slope, step = ratio_newton_step(with_derivatives(numerator, x),
                                            with_derivatives(denominator, x))
            x_new = x - step
            active &= (slope < 0.0) & (low <= x_new) & (x_new <= high)
            finished = active & polish
            x = np.where(active, x_new, x)
            done |= finished
            active &= ~finished
            polish = active & (np.abs(step) <= 1e-10 * np.abs(x))
    return x, done


def rational_maxima(numerator, denominator, scale, f_min, f_max, coarse=None):
    """Largest ``N(u)/|D(u)|²`` over ``u = scale·f``, ``f`` in ``[f_min, f_max]``, for every
    design at once.

    Parameters
    ----------
    numerator, denominator : sequence of ndarray
        Coefficient arrays (ascending powers), each of shape ``(n,)``: ``N`` real, ``D``
        complex.
    scale, f_min, f_max : ndarray
        Shape ``(n,)``.
    coarse : tuple, optional
        :func:`coarse_samples` of ``denominator`` (computed when not given).

    Returns
    -------
    frequency, value, settled : ndarray
        Where and how large the maximum is, and whether Newton settled it (or it lies at a
        band edge); unsettled designs need the one-design path.
    """
    n = scale.shape[0]
    grid, u, dmag2 = coarse if coarse is not None else coarse_samples(denominator, scale,
                                                                       f_min, f_max)
    points = grid.shape[1]
    log_lo, log_hi = np.log(f_min), np.log(f_max)
    num_u = 0.0
    for c in reversed(numerator):
        num_u = num_u * u + np.asarray(c)[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rows = num_u / dmag2
    rows = np.where(np.isfinite(rows), rows, np.inf)  # an exact pole wins the argmax
    k = rows.argmax(axis=1)
    idx = np.arange(n)
    edge = (k == 0) | (k == points - 1)
    inner = np.clip(k, 1, points - 2)
    y0, y1, y2 = rows[idx, inner - 1], rows[idx, inner], rows[idx, inner + 1]
    h = (log_hi - log_lo) / (points - 1)
    curvature = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature < 0.0, 0.5 * (y0 - y2) / curvature, 0.0)
    start = np.exp(np.log(grid[idx, inner]) + np.clip(shift, -0.5, 0.5) * h)
    low, high = scale * grid[idx, inner - 1], scale * grid[idx, inner + 1]
    # A largest sample on a band edge: the maximum may still be inside the edge cell (a peak
    # just inside the band); Newton looks there first.
    first = k == 0
    cell_lo = np.where(first, grid[:, 0], grid[:, -2])
    cell_hi = np.where(first, grid[:, 1], grid[:, -1])
    start = np.where(edge, np.sqrt(cell_lo * cell_hi), start)
    low = np.where(edge, scale * cell_lo, low)
    high = np.where(edge, scale * cell_hi, high)
    num = [np.asarray(c, dtype=float) for c in numerator]
    den = [np.asarray(c, dtype=complex) for c in denominator]
    # Designs Newton leaves go to the one-design path (or to the edge, below).
    x, done = newton_maxima(num, den, scale * start, low, high,
                            active=np.isfinite(np.where(edge, rows[idx, k], y1)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        f_edge = grid[idx, k]
        v_edge = _value(num, den, scale * f_edge)
        v_x = _value(num, den, x)
    # An edge design: the stationary point if Newton found one above the edge's value. Where
    # it found none, the maximum may be the edge itself or a peak too sharp for the samples:
    # the one-design path's zoom decides (left unsettled).
    inside = edge & done & (v_x > v_edge)
    at_edge = edge & ~inside
    settled = np.where(edge, inside, done)
    f = np.where(at_edge, f_edge, x / scale)
    f = np.minimum(np.maximum(f, f_min), f_max)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        value = _value(num, den, scale * f)
    settled &= np.isfinite(value) & (value > 0.0)
    return f, value, settled


def _maxima(numerator, denominator, scale, f_min, f_max, coarse):
    """:func:`rational_maxima`, with the designs it could not settle tried again on the
    one-design path's finer bracket (sharp peaks); what is still unsettled is flagged."""
    f, v, ok = rational_maxima(numerator, denominator, scale, f_min, f_max, coarse)
    again = np.flatnonzero(~ok)
    if again.size:
        sub = lambda c: np.asarray(c)[again]  # noqa: E731
        den = [sub(c) for c in denominator]
        fine = coarse_samples(den, sub(scale), sub(f_min), sub(f_max), COARSE_POINTS)
        f2, v2, ok2 = rational_maxima([sub(c) for c in numerator], den, sub(scale),
                                      sub(f_min), sub(f_max), fine)
        f[again], v[again], ok[again] = f2, v2, ok2
    return f, v, ok


def summary_metrics(ft, baseline, loss, power, voltage, radial_force, force_transfer) -> dict:
    """:data:`METRICS` by name from the batched peaks: ``(value, frequency)`` pairs of peak FT
    [dB, Hz], the baseline [dB, Hz], the ring loss factor, the mean power [W, Hz] and the
    stack voltage [V, Hz]; the peak ring force [N] and the force transfer ratio at f_n."""
    return {
        "peak_ft_db": ft[0], "peak_ft_frequency_hz": ft[1],
        "baseline_peak_ft_db": baseline[0], "baseline_peak_ft_frequency_hz": baseline[1],
        "ft_reduction_db": baseline[0] - ft[0],
        "peak_ring_loss_factor": loss[0], "peak_ring_loss_factor_frequency_hz": loss[1],
        "peak_power_mean_w": power[0], "peak_power_mean_frequency_hz": power[1],
        "peak_radial_force_n": radial_force, "force_transfer_ratio_at_fn": force_transfer,
        "peak_stack_voltage_v": voltage[0], "peak_stack_voltage_frequency_hz": voltage[1],
    }


def batch_ring(values: dict):
    """``(n, arrays, ring)``: the number of designs, every numeric input as an array of shape
    ``(n,)`` (``None`` kept, choices left out) and the ring of Table 10 steps 2-5 for each."""
    n = max(np.size(x) for x in values.values() if x is not None and not isinstance(x, str))
    arr = {k: (None if x is None or isinstance(x, str) else np.broadcast_to(
        np.asarray(x, dtype=float), (n,))) for k, x in values.items()}
    t = tune_ring(arr["kappa"], arr["alpha"], arr["beta"], arr["link_angle"], arr["f_nb"],
                  arr["k_b"], arr["eta_b"], arr.get("link_stiffness"),
                  values.get("frequency_tuning", "report"))
    return n, arr, t


def _ft_terms(values: dict):
    """``(n, arrays, ring, ft)`` of :func:`batch_ring`, with ``ft`` the force
    transmissibility's rational form for every design (eq 4 with the ring of Table 10 steps
    2-5, in ``u = 2π·f·R·C``): its numerator terms ``p``, ``q``, denominator coefficients
    ``den``, the scale ``u/f = 2π·R·C`` [s], the band [Hz] and the coarse samples the peak
    search starts from."""
    n, arr, t = batch_ring(values)
    kappa = np.broadcast_to(t.kappa, (n,))
    rc = np.broadcast_to(t.rc, (n,))
    a = 1.0 - kappa**2
    gk = np.broadcast_to(t.g * t.k_sc, (n,))
    kc = np.broadcast_to(t.k_cage, (n,))
    kb = np.broadcast_to(t.k_b_complex, (n,))
    m = np.broadcast_to(t.m_s / rc**2, (n,))
    p, q = kc + gk, a * kc + gk
    den = [kb * p, 1j * kb * q, -m * (kb + p), -1j * m * (a * kb + q)]
    scale = TWO_PI * rc
    f_min, f_max = arr["f_min"], arr["f_max"]
    coarse = coarse_samples(den, scale, f_min, f_max)
    ft = SimpleNamespace(kappa=kappa, rc=rc, gk=gk, kc=kc, kb=kb, kb2=np.abs(kb) ** 2, p=p,
                         q=q, den=den, scale=scale, f_min=f_min, f_max=f_max, coarse=coarse)
    return n, arr, t, ft


def _ft_peak(ft) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peak FT of :func:`_ft_terms`' designs: frequency [Hz], |FT| [-], settled."""
    zeros = np.zeros(ft.p.shape[0])
    f, v2, ok = _maxima([ft.p * ft.p, zeros, ft.q * ft.q], ft.den, ft.scale, ft.f_min,
                        ft.f_max, ft.coarse)
    return f, np.sqrt(ft.kb2 * v2), ok


def batch_peak_ft(values: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peak force transmissibility of many report designs (a resistor at R_L^max), and
    nothing else: :func:`batch_summary`'s ``peak_ft_db`` without the other metrics (the
    sensitivity chart's ± tolerance rows, 3.5 → 1.1 ms a chart with the checks skipped too).

    Parameters
    ----------
    values : dict
        As for :func:`batch_summary`.

    Returns
    -------
    peak_db, frequency, settled : ndarray
        Peak FT [dB], its frequency [Hz], and False where the one-design path must decide
        (as :func:`batch_summary`'s ``settled`` for this peak).
    """
    _, _, _, ft = _ft_terms(values)
    f, v, ok = _ft_peak(ft)
    with np.errstate(divide="ignore"):
        return decibels(v), f, ok


def batch_summary(values: dict) -> tuple[dict, np.ndarray]:
    """Summary numbers of many report designs (a resistor at R_L^max), vectorised.

    Parameters
    ----------
    values : dict
        Every design input as an array of shape ``(n,)`` (or a scalar), SI units, validated;
        ``capacitance`` and ``link_stiffness`` may be ``None`` for every design.

    Returns
    -------
    metrics, settled : dict of ndarray, ndarray of bool
        :data:`METRICS` plus the inputs the checks need; ``settled`` is False where the
        one-design path must decide.
    """
    n, arr, t, ft = _ft_terms(values)
    kappa, rc, gk, kc, kb2 = ft.kappa, ft.rc, ft.gk, ft.kc, ft.kb2
    den, scale, f_min, f_max, coarse = ft.den, ft.scale, ft.f_min, ft.f_max, ft.coarse
    f_in = arr["f_in"]
    tan_phi = np.broadcast_to(t.tan_phi, (n,))
    zeros = np.zeros(n)
    f_ft, v_ft, ok_ft = _ft_peak(ft)
    g, k_sc = np.broadcast_to(t.g, (n,)), np.broadcast_to(t.k_sc, (n,))
    power_factor = 0.5 * kappa**2 * (f_in * tan_phi) ** 2 * kb2 * g * g * k_sc / rc
    f_pw, v_pw, ok_pw = _maxima([zeros, zeros, np.ones(n)], den, scale, f_min, f_max, coarse)
    v_pw = power_factor * v_pw
    force = (f_in * tan_phi * np.sqrt(kb2) * gk) ** 2
    f_force, v_force, ok_force = _maxima([force, zeros, force], den, scale, f_min, f_max,
                                         coarse)
    f_loss, v_loss = cage.ring_loss_factor_peak(kc, np.broadcast_to(t.k_sc, (n,)),
                                                np.broadcast_to(t.g, (n,)), kappa, rc,
                                                f_min, f_max)
    # The baseline (no ring): its peak at f_n,b or the nearest band edge (closed form).
    baseline, f_b = driveline.baseline_peaks(arr["f_nb"], arr["eta_b"],
                                             np.broadcast_to(t.m_s, (n,)), arr["k_b"],
                                             f_min, f_max)
    with np.errstate(divide="ignore"):
        peak_db = decibels(v_ft)
    h_n = stack.resistive_stiffness_factor(kappa, np.broadcast_to(t.f_n, (n,)), rc)
    k_ring_n = cage.ring_complex_stiffness(kc, np.broadcast_to(t.k_sc, (n,)) * h_n,
                                           np.broadcast_to(t.g, (n,)))
    capacitance = arr.get("capacitance")
    if capacitance is None:
        voltage = np.full(n, np.nan)
        f_voltage = np.full(n, np.nan)
    else:
        voltage = np.sqrt(2.0 * rc / capacitance * v_pw)
        f_voltage = f_pw
    # What the checks need beyond the summary (the ring loss factor at the FT peak).
    h_peak = stack.resistive_stiffness_factor(kappa, f_ft, rc)
    k_ring_peak = cage.ring_complex_stiffness(kc, np.broadcast_to(t.k_sc, (n,)) * h_peak,
                                              np.broadcast_to(t.g, (n,)))
    metrics = {
        **summary_metrics((peak_db, f_ft), (baseline, f_b), (v_loss, f_loss), (v_pw, f_pw),
                          (voltage, f_voltage), f_in * v_ft, np.abs(1.0 - kc / k_ring_n)),
        # for the checks
        "f_n_target_hz": np.broadcast_to(t.f_n, (n,)),
        "k_vr_n_n_per_m": np.broadcast_to(t.k_vr_n, (n,)),
        "k_vr_built_n_per_m": k_ring_n.real,
        "stack_k_sc_n_per_m": np.broadcast_to(t.k_sc if t.stack_k_sc is None
                                              else t.stack_k_sc, (n,)),
        "peak_stack_force_n": np.sqrt(v_force),
        "ring_loss_factor_at_peak_ft": k_ring_peak.imag / k_ring_peak.real,
    }
    settled = ok_ft & ok_pw & ok_force
    return metrics, settled

