"""Shunt circuits on the same stack: resistive, resonant (series R-L) and negative capacitance.

Eq 20 holds for any shunt impedance ``z_L`` (C the free capacitance of the stack):
``H = k~/k_sc = 1 + κ²/(1 − κ² + 1/(jωC z_L))``. The report designs the resistive shunt; the
resonant and negative-capacitance circuits and their tuning rules follow the model-notes
("Shunt circuits and link compliance"). The hardware (κ, k_sc, C, the cage) is the one Table 10
steps 2-5 size for the resistive design, so circuits are compared on equal hardware.

All functions broadcast over numpy arrays, frequency on the last axis, SI units.
"""

from __future__ import annotations

import math

import numpy as np

from .units import TWO_PI
from .validation import as_float

#: The circuits: the report's resistor, a series R-L (resonant) and a series −C_n with R.
SHUNTS = ("resistive", "resonant", "negative_capacitance")
#: How the circuit values are chosen.
TUNINGS = ("rule", "optimal", "manual")
#: Rule tuning of the negative-capacitance shunt: ``c = C_n/C = 1.2``, 20 % above the
#: conservative bound ``c = 1`` of a bare stack (the true limit on this ring, ``C₀/C`` of
#: :func:`negative_capacitance_limit`, is lower: 0.878 at κ 0.7, α 0.2, so the rule keeps a
#: 37 % margin there). De Marneffe & Preumont 2008 warn that the benefit grows as the limit
#: nears, and so does the sensitivity to a drifting C: the project's choice of a margin.
NEGATIVE_CAPACITANCE_RULE_RATIO = 1.2
#: The optimiser keeps ``c`` at least this share above the stability limit ``C₀/C``
#: (the project's choice: 5 % of drift of C or C_n before the circuit goes unstable).
NEGATIVE_CAPACITANCE_MIN_MARGIN = 0.05


def shunt_impedance(shunt, frequency_hz, resistance, inductance=None,
                    negative_capacitance=None):
    """Shunt impedance ``z_L`` [Ω] (model-notes, "Shunt circuits").

    Parameters
    ----------
    shunt : {"resistive", "resonant", "negative_capacitance"}
        ``R``; ``R + jωL``; ``R + 1/(jω(−C_n))`` (series negative capacitance).
    frequency_hz : array_like
        Frequency ``f`` [Hz].
    resistance : array_like
        ``R`` [Ω].
    inductance : array_like, optional
        ``L`` [H] (resonant).
    negative_capacitance : array_like, optional
        ``C_n`` [F] (negative capacitance), positive: the circuit is ``−C_n``.
    """
    omega = TWO_PI * as_float(frequency_hz)
    r = as_float(resistance)
    if shunt == "resistive":
        return r + 0j * omega
    if shunt == "resonant":
        return r + 1j * omega * as_float(inductance)
    if shunt == "negative_capacitance":
        return r + 1j / (omega * as_float(negative_capacitance))
    raise ValueError(f"shunt must be one of {', '.join(SHUNTS)}; got {shunt!r}")


def impedance_polynomial(shunt, capacitance, resistance, inductance=None,
                         negative_capacitance=None) -> tuple[tuple[complex, ...],
                                                             tuple[complex, ...]]:
    """``jωC z_L`` and ``jω z_L`` as polynomials in ``ω`` (ascending coefficients).

    Resistive ``(0, jRC)`` and ``(0, jR)``; resonant ``(0, jRC, −LC)`` and ``(0, jR, −L)``;
    negative capacitance ``(−1/c, jRC)`` and ``(−1/C_n, jR)`` with ``c = C_n/C``. The values
    may be arrays of one shape (many circuits at once); so are the coefficients then.
    """
    c, r = as_float(capacitance), as_float(resistance)
    if shunt == "resistive":
        return (0j, 1j * r * c), (0j, 1j * r)
    if shunt == "resonant":
        ell = as_float(inductance)
        return (0j, 1j * r * c, -ell * c + 0j), (0j, 1j * r, -ell + 0j)
    if shunt == "negative_capacitance":
        cn = as_float(negative_capacitance)
        return (-c / cn + 0j, 1j * r * c), (-1.0 / cn + 0j, 1j * r)
    raise ValueError(f"shunt must be one of {', '.join(SHUNTS)}; got {shunt!r}")


def modal_frequencies(k_b, m_s, k_cage, k_sc, g, kappa):
    """Natural angular frequencies of the driveline mode with the stack shorted and opened
    (model-notes, "Modal coupling") [rad/s].

    ``k_vr = k_cage + k_sc H G`` with ``H = 1`` (short) or ``1/(1−κ²)`` (open), in series with
    the bearing ``k_b``: ``ω² = k_eff/m_s``.

    Parameters
    ----------
    k_b : array_like
        Bearing stiffness (real part) [N/m].
    m_s : array_like
        Shaft mass [kg].
    k_cage, k_sc : array_like
        Cage and short-circuit stack stiffness [N/m].
    g : array_like
        Eq 44 factor ``G`` [-].
    kappa : array_like
        Stack coupling factor [-].

    Returns
    -------
    omega_sc, omega_oc : ndarray
    """
    k_b = as_float(k_b)

    def omega(h):
        k_vr = k_cage + k_sc * h * g
        return np.sqrt(k_b * k_vr / (k_b + k_vr) / m_s)

    return omega(1.0), omega(1.0 / (1.0 - as_float(kappa) ** 2))


def modal_coupling(omega_sc, omega_oc):
    """Modal coupling ``K = sqrt((ω_oc² − ω_sc²)/ω_sc²)`` of the driveline mode [-].

    Not ``κ/sqrt(1−κ²)``: the cage and the bearing dilute the stack's coupling.
    """
    # ω_oc ≥ ω_sc; at a vanishing coupling rounding may swap them by an ulp.
    return np.sqrt(np.maximum(as_float(omega_oc) ** 2 - as_float(omega_sc) ** 2, 0.0)
                   / as_float(omega_sc) ** 2)


def resonant_rule(capacitance, omega_sc, omega_oc):
    """Series R-L tuning for one mode [Ω, H] (model-notes, "Resonant shunt tuning rules").

    An equal-peak rule on *displacement* for one mode: with ``C_p = C/(1+K²)`` the electrical
    resonance goes to ``ω_oc`` (Hagood & von Flotow 1991), ``L = 1/(C_p ω_oc²) = 1/(C ω_sc²)``,
    and the resistance is the forced-response equal-peak value of Thomas, Ducarne & Deü
    (2012), ``R C_p ω_oc = sqrt(3/2) K``. ``C_p`` is the shortcut of a bare stack, not this
    ring's mode-blocked capacitance: the exact ``C_b = C₀/(1+K²)`` (model-notes) is 0.727 C
    against 0.827 C at κ 0.7, α 0.2, and using it makes peak FT *worse*. The rule targets
    displacement, not force transmissibility: measured against the numerical optimum of peak
    FT (``tuning="optimal"``) its gap is 1.2 / 2.0 / 3.3 dB at α 0, 0.3 / 0.4 / 0.4 dB at
    α 0.2, 1.0 / 1.4 / 1.7 dB at α 0.3 and 2.9 / 4.3 / 5.7 dB at α 0.5 (κ 0.5 / 0.7 / 0.9,
    case 1, C 1.6 µF): a starting point, not an optimum.

    Returns
    -------
    resistance, inductance : ndarray
    """
    k = modal_coupling(omega_sc, omega_oc)
    c_p = as_float(capacitance) / (1.0 + k * k)
    inductance = 1.0 / (as_float(capacitance) * as_float(omega_sc) ** 2)
    resistance = math.sqrt(1.5) * k / (c_p * as_float(omega_oc))
    return resistance, inductance


def negative_capacitance_limit(kappa, k_sc, k_cage, g):
    """Stability limit ``C₀/C`` of a series ``−C_n`` on the ring [-] (model-notes, "Negative
    capacitance"): the circuit is stable for ``c = C_n/C > C₀/C``.

    ``C₀ = C[1 − κ² k_env/(k_sc + k_env)]`` is the stack's capacitance working against the
    cage alone, ``k_env = k_cage/G`` referred to its axis (eqs 11-12, 44): the shaft mass is
    free, so at zero frequency the bearing adds nothing. Derivation from the closed loop
    (:func:`negative_capacitance_poles`): with ``x(s) = sCz_L = sCR − 1/c`` eq 20 is
    ``H = (1 + x)/(1 + (1−κ²)x)``, and the shaft's characteristic polynomial
    ``m_s s² (k_b D + N) + k_b N`` (``D = 1 + (1−κ²)x``, ``N = k_cage D + k_sc G (1 + x)``)
    has the constant term ``k_b N(0) = k_b [k_cage (1 − (1−κ²)/c) + k_sc G (1 − 1/c)]``,
    which changes sign, putting a real pole in the right half-plane, at exactly this ``c``.
    The bare stack's bound ``c > 1`` (de Marneffe & Preumont 2008) is the case
    ``k_env → ∞``; any ring is stable somewhat below it (0.944 / 0.878 / 0.760 at κ
    0.5 / 0.7 / 0.9, case 1). A *rise* of C or a drop of C_n moves ``c`` toward the limit.

    Parameters
    ----------
    kappa : array_like
        The stack's coupling as the ring sees it (``κ_eff`` through compliant links) [-].
    k_sc : array_like
        Its short-circuit stiffness as the ring sees it [N/m].
    k_cage : array_like
        Cage stiffness [N/m].
    g : array_like
        Eq 44 factor ``G`` [-].
    """
    k_env = as_float(k_cage) / as_float(g)
    return 1.0 - as_float(kappa) ** 2 * k_env / (as_float(k_sc) + k_env)


def negative_capacitance_poles(kappa, k_sc, k_cage, g, k_b, m_s, capacitance, resistance,
                               negative_capacitance) -> np.ndarray:
    """Poles [rad/s, complex] of the shaft on its bearing and the ring with a series
    ``R, −C_n`` shunt: the roots of the cubic of :func:`negative_capacitance_limit`'s
    derivation (the bearing's real stiffness; a loss factor has no pole form). For one
    design (scalars)."""
    a = 1.0 - kappa**2
    c = negative_capacitance / capacitance
    x = np.array([capacitance * resistance, -1.0 / c])  # x(s), descending powers of s
    d = np.polyadd([1.0], a * x)
    n = np.polyadd(k_cage * d, k_sc * g * np.polyadd([1.0], x))
    char = np.polyadd(np.polymul([m_s, 0.0, 0.0], np.polyadd(k_b * d, n)), k_b * n)
    return np.roots(char)


def negative_capacitance_coupling(kappa, ratio):
    """Effective coupling of the stack with a series ``−C_n`` [-] (de Marneffe & Preumont
    2008): ``κ_eff² = κ² c/(c − 1 + κ²)``, ``c = C_n/C``; on the ring it is stable for
    ``c > C₀/C`` (:func:`negative_capacitance_limit`)."""
    kap2, c = as_float(kappa) ** 2, as_float(ratio)
    return np.sqrt(kap2 * c / (c - 1.0 + kap2))


def negative_capacitance_rule(kappa, capacitance, frequency_hz,
                              ratio=NEGATIVE_CAPACITANCE_RULE_RATIO):
    """Series ``R`` with ``−C_n``: ``C_n = c·C`` and the resistor of the largest loss factor at
    ``frequency_hz`` [Ω, F].

    With ``x = jωRC − 1/c`` eq 20 becomes ``H = (c−1)/(c−1+κ²) · (1 + jωT)/(1 + j(1−κ_eff²)ωT)``
    with ``T = RC c/(c−1)``: the resistive shunt's form with ``κ_eff``, so ``R`` follows eq 30,
    ``ωT sqrt(1 − κ_eff²) = 1``.

    Returns
    -------
    resistance, negative_capacitance : ndarray
    """
    c = as_float(ratio)
    kappa_eff = negative_capacitance_coupling(kappa, c)
    omega = TWO_PI * as_float(frequency_hz)
    resistance = (c - 1.0) / (c * as_float(capacitance) * omega
                              * np.sqrt(1.0 - kappa_eff**2))
    return resistance, c * as_float(capacitance)
