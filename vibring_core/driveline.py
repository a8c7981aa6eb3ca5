"""Simplified driveline: shaft mass on a bearing spring, ring in series (Sec. 1, eqs 1-4).

All functions broadcast over numpy arrays with frequency on the last axis.
"""

from __future__ import annotations

import numpy as np

from .units import TWO_PI, decibels
from .validation import as_float


def complex_spring(stiffness, loss_factor):
    """Complex spring ``k~ = k (1 + jη)`` (eqs 1-2) [N/m]."""
    return as_float(stiffness) * (1.0 + 1j * as_float(loss_factor))


def shaft_mass(k_b, f_nb):
    """Shaft mass ``m_s = k_b / (2π f_n,b)²`` (Table 10 step 2) [kg].

    Parameters
    ----------
    k_b : array_like
        Bearing (baseline) stiffness [N/m].
    f_nb : array_like
        Baseline natural frequency [Hz].
    """
    return k_b / (TWO_PI * as_float(f_nb)) ** 2


def series_stiffness(k_b_complex, k_vr_complex):
    """Series combination ``k~_eff = k~_b k~_vr / (k~_b + k~_vr)`` (eq 3) [N/m]."""
    return k_b_complex * k_vr_complex / (k_b_complex + k_vr_complex)


def dynamic_compliance(frequency_hz, mass, k_eff):
    """Shaft dynamic compliance ``c = x_s/F_in = 1 / (−(2πf)² m_s + k~_eff)`` (Table 10 step 7).

    Parameters
    ----------
    frequency_hz : array_like
        Frequency [Hz].
    mass : array_like
        Shaft mass [kg].
    k_eff : array_like
        Effective complex support stiffness [N/m].

    Returns
    -------
    ndarray
        Complex compliance [m/N]. Exactly at an undamped resonance (a real ``k~_eff`` equal to
        ``(2πf)² m_s``, e.g. the baseline with ``η_b = 0`` at ``f = f_n,b``) it is unbounded and
        returned as ``inf`` (real part), never NaN.
    """
    f = as_float(frequency_hz)
    denominator = k_eff - (f * f) * (TWO_PI**2 * mass)
    return _reciprocal(denominator)


def _reciprocal(z):
    """``1/z`` with ``inf + 0j`` where ``z == 0`` or ``1/z`` overflows (a denormal ``z``;
    numpy would give ``inf + nan j`` and warn)."""
    z = np.asarray(z)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if z.all():  # no exact zero (the usual case): one pass, no mask
            out = 1.0 / z
            if np.isfinite(out).all():
                return out
            return np.where(np.isfinite(out), out, complex(np.inf, 0.0))
        zero = z == 0
        out = 1.0 / np.where(zero, 1.0, z)
        return np.where(zero | ~np.isfinite(out), complex(np.inf, 0.0), out)


def force_transmissibility(frequency_hz, mass, k_eff):
    """Force transmissibility ``FT = F_out/F_in = k~_eff / (−(2πf)² m_s + k~_eff)`` (eq 4) [-].

    ``inf`` exactly at an undamped resonance (see :func:`dynamic_compliance`).
    """
    compliance = dynamic_compliance(frequency_hz, mass, k_eff)
    return times_unbounded(compliance, k_eff)


def times_unbounded(compliance, stiffness):
    """``c·k`` keeping ``inf`` entries as ``inf + 0j`` (``inf·k`` would make a NaN part)."""
    unbounded = np.isinf(compliance)
    with np.errstate(over="ignore"):  # a (numerically) undamped resonance may overflow to inf
        if not np.any(unbounded):
            return compliance * stiffness
        with np.errstate(invalid="ignore"):
            return np.where(unbounded, complex(np.inf, 0.0), compliance * stiffness)


def ring_stiffness_for_shift(k_b, beta):
    """Ring stiffness that moves the natural frequency to ``β f_n,b`` (Table 10 step 3) [N/m].

    With ``k_eff,n = m_s (2π f_n)² = β² k_b``, ``k_vr,n = k_b k_eff,n / (k_b − k_eff,n)
    = k_b β² / (1 − β²)`` (undamped single-degree-of-freedom formula).
    """
    b2 = as_float(beta) ** 2
    return k_b * b2 / (1.0 - b2)


def ring_stiffness_for_shift_complex(k_b, beta, eta_b, ring_loss_factor):
    """Ring stiffness ``k_vr,n`` that moves the resonance to ``β f_n,b`` with the complex
    stiffnesses (Table 10 step 3 solved with damping) [N/m].

    The ring at ``f_n`` is ``k~_vr = k_vr,n (1 + jη_vr)`` (eq 50 with the shunt tuned there)
    and the bearing ``k~_b = k_b (1 + jη_b)``; the real part of their series stiffness (eq 3)
    must equal ``m_s ω_n² = β² k_b``. With ``p = 1/k_vr,n``, ``a = 1/(1 + jη_vr)`` and
    ``b = 1/k~_b`` that is ``T|pa + b|² = Re(pa + b)``, ``T = β² k_b``: a quadratic in ``p``;
    its root nearest the undamped ``1/T − 1/k_b`` is taken. A positive root always exists:
    the real part of the series stiffness runs from 0 (``k_vr,n → 0``) to ``k_b > β² k_b``
    (``k_vr,n → ∞``).

    Parameters
    ----------
    k_b : array_like
        Bearing stiffness [N/m].
    beta : array_like
        Frequency ratio ``f_n/f_n,b`` [-].
    eta_b : array_like
        Bearing loss factor [-].
    ring_loss_factor : array_like
        Ring loss factor at ``f_n``, ``(1−α)η^max`` for the report's shunt [-].
    """
    k_b = as_float(k_b)
    target = as_float(beta) ** 2 * k_b
    a = 1.0 / (1.0 + 1j * as_float(ring_loss_factor))
    b = 1.0 / (k_b * (1.0 + 1j * as_float(eta_b)))
    qa = target * np.abs(a) ** 2
    qb = 2.0 * target * np.real(a * np.conj(b)) - a.real
    qc = target * np.abs(b) ** 2 - b.real
    root = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))  # ≥ 0 but for rounding
    roots = np.stack([(-qb + root) / (2.0 * qa), (-qb - root) / (2.0 * qa)])
    positive = np.where(roots > 0.0, roots, np.inf)
    undamped = 1.0 / target - 1.0 / k_b
    pick = np.abs(positive - undamped).argmin(axis=0)
    p = np.take_along_axis(positive, np.asarray(pick)[None, ...], axis=0)[0]
    return 1.0 / p


def baseline_peaks(natural_frequency_hz, eta_b, mass, k_b, f_min, f_max):
    """Largest baseline (no ring) ``|FT_b|`` [dB] over ``[f_min, f_max]`` and where [Hz], for
    arrays of drivelines (closed form, as :func:`vibring_core.study.baseline_peak` for one).

    ``|FT_b|`` peaks at the natural frequency ``sqrt(k_b/m_s)/2π`` with level
    ``sqrt(1+η²)/η``, or at the nearest band edge; NaN where unbounded (``η_b = 0`` with the
    resonance in the band).
    """
    f_b = np.minimum(np.maximum(natural_frequency_hz, f_min), f_max)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # one branch is used
        at_resonance = 0.5 * decibels(1.0 + eta_b**2) - decibels(eta_b)
        at_edge = decibels(np.abs(force_transmissibility(f_b, mass,
                                                         complex_spring(k_b, eta_b))))
    level = np.where(f_b == natural_frequency_hz, np.where(eta_b == 0.0, np.nan, at_resonance),
                     at_edge)
    return np.where(np.isfinite(level), level, np.nan), f_b
