"""Shunted piezoelectric stack as a complex spring (report Sec. 3.1, eqs 5-31, Table 3).

Conventions
-----------
* Phasors follow eq 5, ``y(t) = Re{y e^{jωt}}``; ``ω = 2πf`` with ``f`` in [Hz].
* Every function broadcasts over numpy arrays; put frequency on the last axis.
* The load impedance ``z_L`` may be any complex impedance [Ω]; the report's case is a resistor.
* Inputs are not range-checked here (this is the hot path); :class:`vibring_core.Design` and
  :func:`stack_parameters` validate. Valid domain: ``0 < κ < 1``, positive ``C``, ``k_sc``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .units import TWO_PI
from .validation import as_float, check_scalar


def element_to_stack(n_elements, area, thickness, compliance, permittivity, piezo_constant):
    """Stack properties from piezo element properties (eq 10, Table 3 row 1).

    Parameters
    ----------
    n_elements : array_like
        Number of elements ``n`` in the stack [-].
    area : array_like
        Element face area ``A`` [m²].
    thickness : array_like
        Element thickness ``l`` [m].
    compliance : array_like
        Elastic compliance at constant field ``s^E`` [m²/N].
    permittivity : array_like
        Permittivity at constant stress ``ε^T`` [F/m].
    piezo_constant : array_like
        Piezo constant ``d`` [C/N] (= [m/V]).

    Returns
    -------
    k_sc : ndarray
        Short-circuit stiffness ``A/(n l s^E)`` [N/m].
    capacitance : ndarray
        Free capacitance ``n A ε^T / l`` [F].
    d_eff : ndarray
        Effective piezo constant ``n d`` [C/N].

    Notes
    -----
    Relies on the assumptions of Table 2 row 5 (uniform stress and field, no glue or end-plate
    compliance); Table 3 prefers stack measurements for that reason.
    """
    n = np.asarray(n_elements, dtype=float)
    k_sc = area / (n * thickness * compliance)
    capacitance = n * area * permittivity / thickness
    d_eff = n * piezo_constant
    return k_sc, capacitance, d_eff


#: The Table 1 stack, Noliac NAC2013-H16 in NCE51: 15.8 mm high, 5 × 5 mm face, κ = 0.72,
#: ε33T/ε0 = 1850 (model-notes). The layer thickness is not in the report: 0.1 mm is stated
#: here (Noliac's plate stacks use layers of that order), and sets the capacitance.
TABLE1_STACK = dict(height=15.8e-3, area=25e-6, layer_thickness=1e-4,
                    relative_permittivity=1850.0, kappa=0.72)

#: Vacuum permittivity ε0 [F/m].
VACUUM_PERMITTIVITY = 8.8541878128e-12


def stack_capacitance(height, layer_thickness, area, relative_permittivity):
    """Free capacitance of a multilayer stack from its geometry (eq 10 with ``n = h/t``) [F].

    ``C = n ε33T A / t`` with ``n = h/t`` layers of thickness ``t``, all electrically in
    parallel. With ``k_sc = A/(n t s33E)`` this gives ``k_sc·C = A² ε33T/(t² s33E)``: a given
    ``k_sc`` and ``C`` are realisable together only with a matching geometry.

    Notes
    -----
    The model-notes write ``k_sc·C = A² ε33T/(l² s33E)`` with ``l = n t``, the stack height; the
    layer count cancels and the length left is the layer thickness ``t`` (the NCE51 stack of
    Table 1: 53.9 N·F/m² with ``t``, 0.0022 with ``h``).

    Parameters
    ----------
    height : array_like
        Stack height ``h`` [m].
    layer_thickness : array_like
        Thickness ``t`` of one layer [m].
    area : array_like
        Face area ``A`` [m²].
    relative_permittivity : array_like
        ``ε33T/ε0`` [-].
    """
    n = as_float(height) / as_float(layer_thickness)
    return n * as_float(relative_permittivity) * VACUUM_PERMITTIVITY * area / layer_thickness


def open_circuit_stiffness(k_sc, d_eff, capacitance):
    """Open-circuit stiffness ``k_oc = 1/(1/k_sc − d_eff²/C)`` (eq 17) [N/m].

    Parameters
    ----------
    k_sc : array_like
        Short-circuit stiffness [N/m].
    d_eff : array_like
        Effective piezo constant [C/N].
    capacitance : array_like
        Free capacitance ``C`` [F].
    """
    return 1.0 / (1.0 / k_sc - d_eff**2 / capacitance)


def coupling_from_stiffness(k_sc, k_oc):
    """Coupling factor ``κ = sqrt(1 − k_sc/k_oc)`` (eq 18) [-]."""
    return np.sqrt(1.0 - np.asarray(k_sc, dtype=float) / k_oc)


def piezo_constant(kappa, capacitance, k_sc):
    """Effective piezo constant ``d_eff = κ sqrt(C / k_sc)`` (eq 19 solved for d_eff) [C/N].

    Parameters
    ----------
    kappa : array_like
        Coupling factor [-].
    capacitance : array_like
        Free capacitance [F].
    k_sc : array_like
        Short-circuit stiffness [N/m].
    """
    return as_float(kappa) * np.sqrt(capacitance / as_float(k_sc))


def coupling_from_piezo(d_eff, k_sc, capacitance):
    """Coupling factor ``κ = sqrt(d_eff² k_sc / C)`` (eq 19) [-]."""
    return np.sqrt(np.asarray(d_eff, dtype=float) ** 2 * k_sc / capacitance)


@dataclass(frozen=True)
class StackParameters:
    """The five stack model parameters of Table 3, mutually consistent through eqs 18-19.

    Attributes
    ----------
    kappa : float
        Coupling factor ``κ`` [-].
    d_eff : float
        Effective piezo constant [C/N].
    capacitance : float
        Free capacitance ``C`` [F].
    k_sc : float
        Short-circuit stiffness [N/m].
    k_oc : float
        Open-circuit stiffness [N/m].
    warnings : tuple of str
        Given values that disagreed with the others and were set aside (``prefer_kappa``).
    """

    kappa: float
    d_eff: float
    capacitance: float
    k_sc: float
    k_oc: float
    warnings: tuple = ()


_STACK_FIELDS = ("kappa", "d_eff", "capacitance", "k_sc", "k_oc")


def stack_parameters(*, kappa=None, d_eff=None, capacitance=None, k_sc=None, k_oc=None,
                     rtol=1e-6, prefer_kappa: bool = False) -> StackParameters:
    """Complete the Table 3 parameter set from any sufficient three of them (eqs 18-19).

    Give three (or more) of ``kappa`` [-], ``d_eff`` [C/N], ``capacitance`` [F], ``k_sc`` [N/m]
    and ``k_oc`` [N/m], from element properties (:func:`element_to_stack`) or from stack
    measurements (Table 3 row 2). The other two follow from ``κ² = 1 − k_sc/k_oc`` (eq 18) and
    ``κ² = d_eff² k_sc / C`` (eq 19). Values given beyond three are checked against those
    relations to ``rtol``.

    A real data sheet is rarely consistent (Noliac NCE51: k33 = 0.72, while d33, s33E and ε33T
    give 0.82 through eq 19). With ``prefer_kappa``, a given ``κ`` with ``C`` and ``k_sc``
    decides: ``d_eff`` and ``k_oc`` follow from them, and a given ``d_eff`` or ``k_oc`` that
    disagrees is set aside with a message in :attr:`StackParameters.warnings` giving both
    numbers, instead of an error.

    Raises
    ------
    ValueError
        A value out of range, too few values, a set that does not determine the rest
        (``{κ, k_sc, k_oc}`` fixes no electrical quantity, ``{κ, d_eff, C}`` no mechanical
        one would, etc.), or an inconsistent set.
    """
    given = {"kappa": kappa, "d_eff": d_eff, "capacitance": capacitance, "k_sc": k_sc,
             "k_oc": k_oc}
    given = {k: v for k, v in given.items() if v is not None}
    if len(given) < 3:
        raise ValueError(
            f"stack_parameters needs at least three of {', '.join(_STACK_FIELDS)}; "
            f"got {len(given)} ({', '.join(given) or 'none'})")
    for name, value in given.items():
        if name == "kappa":
            check_scalar("kappa", value, 0.0, 1.0)
        else:
            check_scalar(name, value, 0.0, None)
    if prefer_kappa and {"kappa", "capacitance", "k_sc"} <= given.keys():
        decided = stack_parameters(kappa=kappa, capacitance=capacitance, k_sc=k_sc)
        notes = []
        if d_eff is not None and not np.isclose(d_eff, decided.d_eff, rtol=rtol, atol=0.0):
            via = float(coupling_from_piezo(d_eff, k_sc, capacitance))
            notes.append(f"d_eff = {d_eff:.4g} C/N with C and k_sc gives κ = {via:.3f} "
                         f"(eq 19) against the given κ = {kappa:.3f}; κ is used and "
                         f"d_eff = {decided.d_eff:.4g} C/N follows")
        if k_oc is not None and not np.isclose(k_oc, decided.k_oc, rtol=rtol, atol=0.0):
            via = float(coupling_from_stiffness(k_sc, k_oc)) if k_oc > k_sc else float("nan")
            notes.append(f"k_oc = {k_oc:.4g} N/m gives κ = {via:.3f} (eq 18) against the "
                         f"given κ = {kappa:.3f}; κ is used and k_oc = {decided.k_oc:.4g} "
                         f"N/m follows")
        return StackParameters(decided.kappa, decided.d_eff, decided.capacitance,
                               decided.k_sc, decided.k_oc, tuple(notes))
    p = dict(given)
    # Fill by repeated application of eqs 18 and 19 in each of their solved forms.
    for _ in range(3):
        if "kappa" not in p and {"k_sc", "k_oc"} <= p.keys():
            if p["k_oc"] <= p["k_sc"]:
                raise ValueError(f"k_oc must be greater than k_sc={p['k_sc']:g} N/m (eq 18); "
                                 f"got {p['k_oc']:g}")
            p["kappa"] = float(coupling_from_stiffness(p["k_sc"], p["k_oc"]))
        if "kappa" not in p and {"d_eff", "k_sc", "capacitance"} <= p.keys():
            p["kappa"] = float(coupling_from_piezo(p["d_eff"], p["k_sc"], p["capacitance"]))
            if not p["kappa"] < 1.0:
                raise ValueError(f"d_eff² k_sc / C must be in (0, 1) (eq 19); got "
                                 f"{p['kappa']**2:g}")
        if "kappa" in p:
            kap2 = p["kappa"] ** 2
            if "k_oc" not in p and "k_sc" in p:
                p["k_oc"] = p["k_sc"] / (1.0 - kap2)
            if "k_sc" not in p and "k_oc" in p:
                p["k_sc"] = p["k_oc"] * (1.0 - kap2)
            if "k_sc" in p:
                if "capacitance" not in p and "d_eff" in p:
                    p["capacitance"] = p["d_eff"] ** 2 * p["k_sc"] / kap2
                if "d_eff" not in p and "capacitance" in p:
                    p["d_eff"] = float(np.sqrt(kap2 * p["capacitance"] / p["k_sc"]))
            if "k_sc" not in p and {"d_eff", "capacitance"} <= p.keys():
                p["k_sc"] = kap2 * p["capacitance"] / p["d_eff"] ** 2
    missing = [k for k in _STACK_FIELDS if k not in p]
    if missing:
        raise ValueError(f"stack_parameters cannot determine {', '.join(missing)} from "
                         f"{', '.join(given)}; give a mechanical and an electrical quantity")
    result = StackParameters(**{k: float(p[k]) for k in _STACK_FIELDS})  # type: ignore
    # Consistency of everything that was given (eqs 18 and 19 both hold by construction).
    k18 = float(coupling_from_stiffness(result.k_sc, result.k_oc))
    k19 = float(coupling_from_piezo(result.d_eff, result.k_sc, result.capacitance))
    for name, value in (("kappa (eq 18)", k18), ("kappa (eq 19)", k19)):
        if not np.isclose(value, result.kappa, rtol=rtol, atol=0.0):
            raise ValueError(f"stack parameters are inconsistent: {name} gives κ = {value:.6g}"
                             f" but κ = {result.kappa:.6g}; relative tolerance {rtol:g}")
    return result


def _split_infinite(load_impedance):
    """Return ``(z, is_open)``: the impedance with infinite entries replaced by 1, and a mask."""
    z = np.asarray(load_impedance, dtype=complex)
    is_open = np.isinf(z)
    return np.where(is_open, 1.0, z), is_open


def stiffness_factor(kappa, frequency_hz, capacitance, load_impedance):
    """Ratio ``H = k~/k_sc`` of complex to short-circuit stiffness for any shunt (eq 20) [-].

    ``H = 1 + κ² / (1 − κ² + 1/(jωC z_L))``.

    Parameters
    ----------
    kappa : array_like
        Stack coupling factor ``κ`` in (0, 1) [-].
    frequency_hz : array_like
        Frequency ``f`` [Hz]; last axis.
    capacitance : array_like
        Free stack capacitance ``C`` [F].
    load_impedance : array_like
        Complex shunt impedance ``z_L`` [Ω]; ``0`` gives ``H = 1`` (short circuit) and
        ``np.inf`` gives ``H = 1/(1−κ²)`` (open circuit, eq 17).
    """
    kap2 = np.asarray(kappa, dtype=float) ** 2
    z, open_circuit = _split_infinite(load_impedance)
    x = 1j * TWO_PI * np.asarray(frequency_hz, dtype=float) * capacitance * z  # jωC z_L
    # κ²/(1 − κ² + 1/x) written as κ² x/((1 − κ²) x + 1): finite at z_L = 0; z_L = ∞ is a limit.
    ratio = np.where(open_circuit, kap2 / (1.0 - kap2), kap2 * x / ((1.0 - kap2) * x + 1.0))
    return 1.0 + ratio


def resistive_stiffness_factor(kappa, frequency_hz, time_constant):
    """``H`` of eq 20 for a resistive shunt, in terms of ``RC`` only (Table 10 steps 5-6) [-].

    ``H = 1 + κ² / (1 − κ² + 1/(jωRC))``; this is the hot path of the driveline study.

    Parameters
    ----------
    kappa : array_like
        Coupling factor ``κ`` [-].
    frequency_hz : array_like
        Frequency ``f`` [Hz].
    time_constant : array_like
        ``R_L C`` [s].

    Notes
    -----
    Table 10 step 6 prints ``f_n`` inside ``H``; that is a typo (model-notes): the spectrum uses
    the running frequency ``f``.

    Evaluated in real arithmetic: with ``u = ωRC`` and ``a = 1 − κ²``, eq 20 is
    ``H = (1 + ju)/(1 + jau)``, so ``Im H = q = κ² u/(1 + a² u²)`` and
    ``Re H = (1 + a u²)/(1 + a² u²) = 1 + a u q`` (their ratio is eq 29).
    """
    kap2 = as_float(kappa) ** 2
    a = 1.0 - kap2
    u = as_float(frequency_hz) * (TWO_PI * time_constant)  # ωRC
    au = a * u
    q = kap2 * u / (1.0 + au * au)
    if np.ndim(q) == 0:
        return complex(1.0 + au * q, q)
    h = np.empty(np.shape(q), dtype=complex)
    h.real = 1.0 + au * q
    h.imag = q
    return h


def complex_stiffness(k_sc, kappa, frequency_hz, capacitance, load_impedance):
    """Complex stack stiffness ``k~ = k_sc H`` (eq 20) [N/m]."""
    return k_sc * stiffness_factor(kappa, frequency_hz, capacitance, load_impedance)


def complex_stiffness_from_piezo(k_sc, d_eff, capacitance, frequency_hz, load_impedance):
    """Complex stack stiffness from the constitutive form (eq 16) [N/m].

    ``k~ = 1 / (1/k_sc − d_eff²/(C + 1/(jω z_L)))``; equal to eq 20 through eq 19.
    """
    z, open_circuit = _split_infinite(load_impedance)
    x = 1j * TWO_PI * np.asarray(frequency_hz, dtype=float) * z  # jω z_L
    # d²/(C + 1/x) written as d² x/(C x + 1); z_L = ∞ is the limit d²/C.
    electrical = np.where(open_circuit, d_eff**2 / capacitance + 0j,
                          d_eff**2 * x / (capacitance * x + 1.0))
    return 1.0 / (1.0 / k_sc - electrical)


def stack_voltage(force, d_eff, capacitance, frequency_hz, load_impedance):
    """Stack voltage phasor ``V = −d_eff F / (C + 1/(jω z_L))`` (eq 14) [V].

    Parameters
    ----------
    force : array_like
        Stack force phasor ``F`` [N], tension positive (``F = −F'``).
    d_eff, capacitance : array_like
        Effective piezo constant [C/N] and free capacitance [F].
    frequency_hz : array_like
        Frequency [Hz].
    load_impedance : array_like
        Shunt impedance ``z_L`` [Ω].
    """
    omega = TWO_PI * np.asarray(frequency_hz, dtype=float)
    return -d_eff * np.asarray(force) / (capacitance + 1.0 / (1j * omega * load_impedance))


def load_power(voltage, load_impedance):
    """Electrical power into the shunt from the voltage phasor (eq 15).

    Returns
    -------
    power_complex : ndarray
        ``P_L = V²/z_L`` as printed in eq 15 [W]; for a resistor ``|P_L|`` is the *peak*
        instantaneous power.
    power_mean : ndarray
        Time-averaged power ``|V|² Re(1/z_L) / 2`` [W] (model-notes: half the peak).
    """
    v = np.asarray(voltage)
    z = np.asarray(load_impedance, dtype=complex)
    return v**2 / z, 0.5 * np.abs(v) ** 2 * np.real(1.0 / z)


def resistive_power(stack_force, kappa, k_sc, frequency_hz, time_constant):
    """Peak electrical power in a resistive shunt from the stack force (Table 10 step 8) [W].

    ``|P_L| = κ² |F'|² / (k_sc |1 + 1/(jωRC)|² RC)``; the mean power is half of it.

    Notes
    -----
    Table 10 step 8 prints ``f_n``; the running frequency ``f`` is used (model-notes). The value
    depends on ``R`` and ``C`` only through ``RC``.
    """
    u = as_float(frequency_hz) * (TWO_PI * time_constant)
    force = np.asarray(stack_force)
    force2 = (force * force.conjugate()).real  # |F'|²
    u2 = u * u
    return (as_float(kappa) ** 2 / (k_sc * time_constant)) * force2 * u2 / (u2 + 1.0)


def loss_factor(kappa, frequency_hz, capacitance, resistance):
    """Stack loss factor for a resistive shunt (eq 29) [-].

    ``η = κ² ωCR / (1 + (1−κ²)(ωCR)²)``.
    """
    kap2 = np.asarray(kappa, dtype=float) ** 2
    u = TWO_PI * np.asarray(frequency_hz, dtype=float) * capacitance * resistance
    return kap2 * u / (1.0 + (1.0 - kap2) * u**2)


def optimal_resistance(kappa, frequency_hz, capacitance):
    """Resistance that maximises the loss factor at ``f`` (eq 30) [Ω].

    ``R_L^max = 1 / (ωC sqrt(1 − κ²))``.
    """
    kap2 = np.asarray(kappa, dtype=float) ** 2
    return 1.0 / (TWO_PI * np.asarray(frequency_hz, dtype=float) * capacitance
                  * np.sqrt(1.0 - kap2))


def max_loss_factor(kappa):
    """Largest stack loss factor reachable with a resistor (eq 31) [-].

    ``η^max = κ² / (2 sqrt(1 − κ²))``.
    """
    kap2 = as_float(kappa) ** 2
    return kap2 / (2.0 * np.sqrt(1.0 - kap2))
