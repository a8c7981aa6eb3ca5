"""Driveline damping study (report Sec. 3.4, Table 10 steps 1-8) and its result object.

:func:`tune_ring` is steps 2-5 (choose the ring for the frequency shift, tune ``RC``, back out
``k_sc``); :func:`driveline_spectra` is steps 6-8 (the spectra); both broadcast, so several
designs are computed at once by giving e.g. ``kappa[:, None]`` against a frequency row.
:func:`compute_spectra` runs the study for one :class:`~vibring_core.Design` and adds the
summary numbers, with peaks refined beyond the grid.

Departures from the report (model-notes):

* steps 6 and 8 print ``f_n`` inside ``H`` and ``P_L``; the running frequency ``f`` is used;
* ``P_L`` of eq 15 with phasor amplitudes is the peak instantaneous power; the mean power
  ``|P_L|/2`` is reported beside it;
* an undamped baseline (``η_b = 0``) has an unbounded peak, reported as ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache

import numpy as np

from . import cage, driveline, stack
from .circuit import Circuit, circuit_peaks, circuit_polynomials, real_stiffness_zero
from .design import Design
from .sizing import RingTuning, tune_ring  # noqa: F401  (Table 10 steps 2-5, re-exported)
from .ring import (Driveline, Ring, build, constants, design_circuit, implied_inputs,  # noqa: F401
                   modal_coupling_of, natural_frequency)
from .peaks import (COARSE_POINTS, coarse_vertex, horner, rational_maximum, rational_peak,
                    refine_maxima)
from .units import TWO_PI, decibels, decibels_scalar
from .validation import as_float, check_array


def loss_factor(k):
    """Loss factor ``Im k / Re k`` [-] of a complex stiffness (or stiffness factor) ``k``
    (eqs 20, 29).

    Where ``Re k`` is exactly zero (a negative-capacitance shunt equal to the stack's
    capacitance cancels the stack's real stiffness) it is unbounded: ``±inf``, without a
    warning, as the undamped baseline at its resonance.
    """
    k = np.asarray(k)
    with np.errstate(divide="ignore"):
        return k.imag / k.real


def driveline_spectra(frequency_hz, tuning: RingTuning, force_in, capacitance=None,
                      baseline: bool = True, load_impedance=None) -> dict:
    """Spectra of the ring in the driveline (Table 10 steps 6-8).

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies [Hz], last axis.
    tuning : RingTuning
        From :func:`tune_ring`.
    force_in : array_like
        Input force amplitude ``F_in`` [N].
    capacitance : float, optional
        Free stack capacitance [F]; when given the stack voltage is computed (eq 14).
    baseline : bool, default True
        Also compute the baseline (no ring) spectra.
    load_impedance : array_like, optional
        Shunt impedance ``z_L`` [Ω] on ``frequency_hz`` (any circuit, eq 20; needs
        ``capacitance``); default the report's resistor ``R_L = RC/C`` (or, without a
        capacitance, the resistive shunt in terms of ``RC`` alone).

    Returns
    -------
    dict of ndarray
        ``stack_stiffness`` k~ [N/m], ``ring_stiffness`` k~_vr [N/m], ``effective_stiffness``
        k~_eff [N/m], ``dynamic_compliance`` c [m/N], ``force_transmissibility`` FT [-],
        ``baseline_force_transmissibility`` [-], ``baseline_dynamic_compliance`` [m/N] (both
        ``inf`` exactly at ``f = f_n,b`` when ``η_b = 0``: the undamped peak is unbounded),
        ``external_force`` F_ext [N], ``stack_force`` F' [N] (compression positive),
        ``stack_loss_factor`` and ``ring_loss_factor`` [-] (``Im/Re`` of k~ and k~_vr),
        ``power_peak`` ``|P_L|`` [W], ``power_mean`` ``|P_L|/2`` [W], and ``stack_voltage`` V [V]
        (complex) when ``capacitance`` is given.
    """
    f = as_float(frequency_hz)
    t = tuning
    # Step 6: complex stiffness spectra (running frequency f inside H, not f_n).
    if load_impedance is None:
        h = stack.resistive_stiffness_factor(t.kappa, f, t.rc)
    else:
        h = stack.stiffness_factor(t.kappa, f, capacitance, load_impedance)
    k_stack = t.k_sc * h
    k_ring = cage.ring_complex_stiffness(t.k_cage, k_stack, t.g)
    k_eff = driveline.series_stiffness(t.k_b_complex, k_ring)
    # Step 7: driveline performance.
    compliance = driveline.dynamic_compliance(f, t.m_s, k_eff)
    ft = compliance * k_eff
    # Step 8: forced response (f, not f_n, inside P_L).
    f_ext = force_in * ft
    f_stack = (force_in * t.tan_phi) * ft * cage.force_transfer_ratio(t.k_cage, k_ring)
    voltage = None
    if load_impedance is None:
        power_peak = stack.resistive_power(f_stack, t.kappa, t.k_sc, f, t.rc)
        power_mean = 0.5 * power_peak
    else:  # eq 15 with the circuit: |P_L| = |V|²/|z_L|, mean |V|² Re(1/z_L)/2
        voltage = stack.stack_voltage(-f_stack, stack.piezo_constant(t.kappa, capacitance,
                                                                     t.k_sc),
                                      capacitance, f, load_impedance)
        v2 = (voltage * voltage.conjugate()).real
        power_peak = v2 / np.abs(load_impedance)
        power_mean = 0.5 * v2 * np.real(1.0 / np.asarray(load_impedance))
    out = {
        "stack_stiffness": k_stack,
        "ring_stiffness": k_ring,
        "effective_stiffness": k_eff,
        "dynamic_compliance": compliance,
        "force_transmissibility": ft,
        "external_force": f_ext,
        "stack_force": f_stack,
        "stack_loss_factor": loss_factor(h),
        "ring_loss_factor": loss_factor(k_ring),
        "power_peak": power_peak,
        "power_mean": power_mean,
    }
    if baseline:
        out["baseline_dynamic_compliance"] = driveline.dynamic_compliance(f, t.m_s,
                                                                          t.k_b_complex)
        out["baseline_force_transmissibility"] = driveline.times_unbounded(
            out["baseline_dynamic_compliance"], t.k_b_complex)
    if voltage is not None:
        out["stack_voltage"] = voltage
    elif capacitance is not None:  # eq 14, with F = −F' and d_eff from κ, C and k_sc (eq 19)
        out["stack_voltage"] = stack.stack_voltage(
            -f_stack, stack.piezo_constant(t.kappa, capacitance, t.k_sc), capacitance, f,
            t.rc / capacitance)
    return out


@dataclass(frozen=True)
class Derived:
    """Scalar design quantities of Table 10 steps 2-5 (SI units)."""

    m_s_kg: float
    f_n_target_hz: float
    k_vr_n_n_per_m: float
    rc_s: float
    eta_max: float
    eta_vr_max: float
    g: float
    k_n_n_per_m: float
    k_sc_n_per_m: float
    k_oc_n_per_m: float
    k_cage_n_per_m: float
    r_l_ohm: float | None = None
    d_eff_c_per_n: float | None = None
    #: With compliant links: the stack's own κ and k_sc (``k_sc_n_per_m``, ``k_oc_n_per_m``
    #: and ``eta_max`` above are then the stack's as seen through the links, κ_eff's).
    stack_kappa: float | None = None
    kappa_eff: float | None = None
    stack_k_sc_n_per_m: float | None = None

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        if self.r_l_ohm is None:
            del out["r_l_ohm"], out["d_eff_c_per_n"]
        for name in ("stack_kappa", "kappa_eff", "stack_k_sc_n_per_m"):
            if out[name] is None:
                del out[name]
        return out


@dataclass(frozen=True)
class Summary:
    """Headline numbers; peaks are refined beyond the grid over ``[f_min, f_max]``.

    ``baseline_peak_ft_db`` and ``ft_reduction_db`` are ``None`` when the baseline peak is
    unbounded (``η_b = 0`` with ``f_n,b`` in the band); ``peak_ring_loss_factor`` is ``None``
    when the ring's real stiffness reaches zero in the band (``ring_stiffness_zero_hz``).
    ``peak_stack_voltage_v`` is ``None`` without a capacitance.
    """

    peak_ft_db: float | None
    peak_ft_frequency_hz: float
    baseline_peak_ft_db: float | None
    baseline_peak_ft_frequency_hz: float
    ft_reduction_db: float | None
    peak_ring_loss_factor: float | None
    peak_ring_loss_factor_frequency_hz: float
    peak_power_mean_w: float
    peak_power_mean_frequency_hz: float
    peak_radial_force_n: float
    force_transfer_ratio_at_fn: float
    peak_stack_voltage_v: float | None = None
    peak_stack_voltage_frequency_hz: float | None = None
    #: The circuit's values, given for every circuit but the report's (a resistive shunt at
    #: R_L^max, whose value is ``Derived.r_l_ohm``).
    shunt_resistance_ohm: float | None = None
    shunt_inductance_h: float | None = None
    shunt_negative_capacitance_f: float | None = None
    #: The driveline mode's modal coupling K (model-notes), with any circuit but the report's.
    modal_coupling: float | None = None
    #: Where the ring's real stiffness ``Re k~_vr`` reaches zero in the band [Hz] (any circuit
    #: but a resistor's, whose ``Re H ≥ 1``): there the ring loss factor is unbounded, so
    #: ``peak_ring_loss_factor`` is ``None`` and its frequency this one.
    ring_stiffness_zero_hz: float | None = None

    #: Fields left out of :meth:`to_dict` when ``None``.
    OPTIONAL = ("peak_stack_voltage_v", "peak_stack_voltage_frequency_hz",
                "shunt_resistance_ohm", "shunt_inductance_h", "shunt_negative_capacitance_f",
                "modal_coupling", "ring_stiffness_zero_hz")

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in self.OPTIONAL:
            if out[name] is None:
                del out[name]
        return out


@dataclass(frozen=True, eq=False)
class Spectra:
    """Result of :func:`compute_spectra`: the spectra on the grid plus derived and summary numbers.

    Arrays share the shape of ``frequency_hz``. Complex arrays are phasors; the force and
    power arrays are for the input force amplitude ``F_in``.
    """

    inputs: dict
    frequency_hz: np.ndarray
    force_transmissibility: np.ndarray
    baseline_force_transmissibility: np.ndarray
    dynamic_compliance: np.ndarray
    baseline_dynamic_compliance: np.ndarray
    stack_stiffness: np.ndarray
    ring_stiffness: np.ndarray
    stack_force: np.ndarray
    stack_loss_factor: np.ndarray
    ring_loss_factor: np.ndarray
    power_mean: np.ndarray
    power_peak: np.ndarray
    derived: Derived
    summary: Summary
    stack_voltage: np.ndarray | None = None
    tuning: RingTuning = field(repr=False, default=None)
    #: The shunt circuit, for any but the report's resistive shunt at R_L^max (else ``None``).
    circuit: Circuit | None = field(repr=False, default=None)
    #: The ring as built at the target ``f_n``: ``k~_vr(f_n)`` [N/m] (complex; eq 42 with the
    #: stack seen through its links and its circuit as built), which the checks judge.
    built_ring_stiffness_at_fn: complex | None = field(repr=False, default=None)
    #: The hardware evaluated: the ring as built and its driveline (:mod:`vibring_core.ring`).
    ring: Ring | None = field(repr=False, default=None)
    driveline: Driveline | None = field(repr=False, default=None)

    @property
    def force_transmissibility_db(self) -> np.ndarray:
        """``20 log10 |FT|`` [dB]."""
        return decibels(np.abs(self.force_transmissibility))


@lru_cache(maxsize=16)
def frequency_grid(f_min: float, f_max: float, points: int) -> np.ndarray:
    """Log-spaced grid from ``f_min`` to ``f_max`` [Hz], both ends included exactly.

    The result is cached and read-only (the explorer asks for the same grid on every move).
    """
    grid = np.geomspace(f_min, f_max, points)
    grid[0], grid[-1] = f_min, f_max
    grid.flags.writeable = False
    return grid


@lru_cache(maxsize=16)
def baseline_on_grid(f_min: float, f_max: float, points: int, f_nb: float, k_b: float,
                      eta_b: float) -> tuple[np.ndarray, np.ndarray]:
    """Baseline dynamic compliance and force transmissibility on :func:`frequency_grid`.

    They depend on the driveline alone, not on the ring, so a move of κ, α, β, the link angle
    or ``F_in`` reuses them; the arrays are read-only. Computed exactly as in
    :func:`driveline_spectra`.
    """
    f = frequency_grid(f_min, f_max, points)
    m_s = driveline.shaft_mass(k_b, f_nb)
    k_b_complex = driveline.complex_spring(k_b, eta_b)
    compliance = driveline.dynamic_compliance(f, m_s, k_b_complex)
    ft = driveline.times_unbounded(compliance, k_b_complex)
    compliance.flags.writeable = ft.flags.writeable = False
    return compliance, ft


def compute_spectra(design: Design, frequency_hz=None) -> Spectra:
    """Run the driveline damping study (Table 10) for one design: :func:`~vibring_core.ring.
    build` (steps 2-5 and the circuit) followed by :func:`ring_spectra` (steps 6-8) at the
    target ``f_n``.

    Parameters
    ----------
    design : Design
        The inputs; validated first.
    frequency_hz : array_like, optional
        Frequencies [Hz], positive and finite; default: the design's log grid
        (``f_min``, ``f_max``, ``points``). Summary peaks are searched over
        ``[f_min, f_max]`` of the design when this is omitted, else over the span of the given
        frequencies, and never depend on the number of points.

    Returns
    -------
    Spectra
        With ``derived`` the design's intent (target ``f_n``, ``k_vr,n``, …) and everything
        else the ring as built; ``ring`` and ``driveline`` the hardware evaluated.

    Raises
    ------
    ValueError
        Invalid design or frequencies (message names the parameter, range and value).
    """
    p = design.validate()  # one read of the parameters: param attribute access is slow
    ring, line, t, _ = build(p)
    s = ring_spectra(ring, line, frequency_hz, inputs=p, reference_hz=float(t.f_n))
    return replace(s, derived=derived_numbers(t, p["capacitance"]))


def derived_numbers(t: RingTuning, capacitance: float | None) -> Derived:
    """:class:`Derived` of Table 10 steps 2-5 constants ``t`` (the design's, or a ring's as
    built from :func:`~vibring_core.ring.constants`)."""
    r_l = None if capacitance is None else float(t.rc) / capacitance
    return Derived(
        m_s_kg=float(t.m_s), f_n_target_hz=float(t.f_n), k_vr_n_n_per_m=float(t.k_vr_n),
        rc_s=float(t.rc), eta_max=float(t.eta_max), eta_vr_max=float(t.eta_vr_max),
        g=float(t.g), k_n_n_per_m=float(t.k_n), k_sc_n_per_m=float(t.k_sc),
        k_oc_n_per_m=float(t.k_sc / (1.0 - t.kappa**2)), k_cage_n_per_m=float(t.k_cage),
        r_l_ohm=r_l,
        d_eff_c_per_n=None if capacitance is None else float(
            stack.piezo_constant(t.kappa, capacitance, t.k_sc)),
        **({} if t.stack_kappa is None else dict(
            stack_kappa=float(t.stack_kappa), kappa_eff=float(t.kappa),
            stack_k_sc_n_per_m=float(t.stack_k_sc))))


def ring_inputs(ring: Ring, line: Driveline, reference_hz: float,
                settings: dict | None = None) -> dict:
    """The inputs a ring evaluated on its own is judged with: the design's defaults, then
    ``settings`` (grid, ratings, options), then the numbers the ring and driveline imply
    (:func:`~vibring_core.ring.implied_inputs`), which no setting overrides."""
    defaults = {name: q.default for name, q in Design.input_parameters().items()}
    for name in Design.CIRCUIT_VALUES:
        defaults[name] = None
    return {**defaults, **(settings or {}), **implied_inputs(ring, line, reference_hz)}


def ring_spectra(ring: Ring, line: Driveline, frequency_hz=None, *, inputs: dict | None = None,
                 settings: dict | None = None, reference_hz: float | None = None) -> Spectra:
    """The response of a ring as built in a driveline (Table 10 steps 6-8): the one response
    function, for a ring a design derives (:func:`compute_spectra`) or one written down from
    its parts.

    Parameters
    ----------
    ring : Ring
        The hardware (:class:`~vibring_core.ring.Ring`).
    line : Driveline
        The bearing, shaft and input force (:class:`~vibring_core.ring.Driveline`).
    frequency_hz : array_like, optional
        Frequencies [Hz]; default the log grid of ``inputs`` (``f_min``, ``f_max``,
        ``points``; the design's defaults 10 Hz-10 kHz, 2001 points).
    inputs : dict, optional
        A design's validated inputs, kept as they are (:func:`compute_spectra`).
    settings : dict, optional
        Without ``inputs``: the grid, ratings and options to judge the ring with
        (:func:`ring_inputs`; design input names, SI).
    reference_hz : float, optional
        Where the force transfer ratio and the built ring's stiffness are stated [Hz]: a
        design's target ``f_n``; default the driveline's natural frequency with this ring
        (:func:`~vibring_core.ring.natural_frequency`).

    Returns
    -------
    Spectra
        ``derived`` holds the ring's numbers as built at ``reference_hz``.

    Raises
    ------
    ValueError
        Invalid frequencies or grid, or a circuit that leaves the mode undamped.
    """
    if reference_hz is None:
        reference_hz = natural_frequency(ring, line)
        if not math.isfinite(reference_hz):
            raise ValueError("ring: no natural frequency below f_nb with this ring in this "
                             "driveline (its real stiffness vanishes or is negative); check "
                             "k_sc, k_cage and the circuit")
    p = inputs if inputs is not None else ring_inputs(ring, line, reference_hz, settings)
    if frequency_hz is None:
        if not p["f_min"] < p["f_max"]:
            raise ValueError(f"f_min must be less than f_max={p['f_max']:g} Hz; got "
                             f"{p['f_min']:g}")
        f = frequency_grid(p["f_min"], p["f_max"], p["points"])
        band = (p["f_min"], p["f_max"])
    else:
        f = check_array("frequency_hz", frequency_hz, 0.0, None)
        if f.size == 0:
            raise ValueError("frequency_hz must hold at least one frequency in (0, inf); got []")
        band = (float(f.min()), float(f.max()))
    t = constants(ring, line, reference_hz)
    capacitance = ring.capacitance
    # How the circuit was chosen: the design's tuning, or for a ring on its own "as built".
    circuit = ring.circuit(p.get("shunt_tuning", "manual") if inputs is not None
                           else "as built")
    if circuit is not None:
        circuit = replace(circuit, modal_coupling=modal_coupling_of(t))
    z = None if circuit is None else circuit.impedance(f)
    if frequency_hz is None:
        s = driveline_spectra(f, t, line.f_in, capacitance, baseline=False, load_impedance=z)
        s["baseline_dynamic_compliance"], s["baseline_force_transmissibility"] = (
            baseline_on_grid(p["f_min"], p["f_max"], p["points"], line.f_nb, line.k_b,
                              line.eta_b))
    else:
        s = driveline_spectra(f, t, line.f_in, capacitance, load_impedance=z)
    if circuit is None:
        summary = summarise(p, t, band, (f, s) if frequency_hz is None else None)
    else:
        summary = summarise_circuit(p, t, band, circuit)
    return Spectra(
        inputs=p, frequency_hz=f,
        force_transmissibility=s["force_transmissibility"],
        baseline_force_transmissibility=s["baseline_force_transmissibility"],
        dynamic_compliance=s["dynamic_compliance"],
        baseline_dynamic_compliance=s["baseline_dynamic_compliance"],
        stack_stiffness=s["stack_stiffness"], ring_stiffness=s["ring_stiffness"],
        stack_force=s["stack_force"], stack_loss_factor=s["stack_loss_factor"],
        ring_loss_factor=s["ring_loss_factor"], power_mean=s["power_mean"],
        power_peak=s["power_peak"], derived=derived_numbers(t, capacitance), summary=summary,
        stack_voltage=s.get("stack_voltage"), tuning=t, circuit=circuit,
        built_ring_stiffness_at_fn=built_ring_stiffness(t, float(t.f_n), capacitance,
                                                        circuit),
        ring=ring, driveline=line)


def built_ring_stiffness(t: RingTuning, frequency_hz, capacitance=None,
                         circuit: Circuit | None = None):
    """``k~_vr`` of the ring as built at ``frequency_hz`` [N/m] (eqs 20, 42): the stack as
    seen through its links (``t.kappa``, ``t.k_sc``) and its circuit as built (``circuit``;
    without one, the report's resistor given by ``t.rc``). Broadcasts."""
    if circuit is None:
        h = stack.resistive_stiffness_factor(t.kappa, frequency_hz, t.rc)
    else:
        h = stack.stiffness_factor(t.kappa, frequency_hz, capacitance,
                                   circuit.impedance(frequency_hz))
    return cage.ring_complex_stiffness(t.k_cage, t.k_sc * h, t.g)


def circuit_ring_loss_peak(t: RingTuning, capacitance: float, circuit: Circuit,
                           band: tuple[float, float]) -> tuple[float, float]:
    """Largest ring loss factor ``Im/Re k~_vr`` over ``band`` with ``circuit`` [Hz, -]
    (eqs 20, 42, 50), by the dense search of :func:`~vibring_core.peaks.refine_maxima`."""
    def evaluate(f, which):
        h = stack.stiffness_factor(t.kappa, f, capacitance, circuit.impedance(f))
        return loss_factor(cage.ring_complex_stiffness(t.k_cage, t.k_sc * h, t.g))

    found = refine_maxima(evaluate, band[0], band[1], 1)
    return found[0][0], found[1][0]


def summarise_circuit(p: dict, t: RingTuning, band: tuple[float, float], circuit: Circuit
                      ) -> Summary:
    """:func:`summarise` for any circuit: exact peaks from the circuit's polynomials
    (:func:`~vibring_core.circuit.circuit_polynomials`), the ring loss factor's numerically."""
    capacitance, f_in = p["capacitance"], p["f_in"]
    peaks = circuit_peaks(circuit_polynomials(t, capacitance, circuit, f_in), band,
                          split=circuit.shunt == "resonant")
    (f_ft, v_ft), (f_power, v_power), (f_v, v_v) = (peaks["ft"], peaks["power"],
                                                    peaks["voltage"])
    if not all(0.0 <= v < math.inf for v in (v_ft, v_power, v_v)):
        values = ", ".join(f"{name}={p[name]:g}" for name in ("resistance", "inductance",
                                                               "negative_capacitance")
                           if p.get(name) is not None and p["shunt_tuning"] == "manual")
        raise ValueError(
            f"resistance: the {circuit.shunt.replace('_', '-')} circuit "
            f"({values or circuit.tuning}) leaves the driveline mode undamped: peak FT is "
            f"unbounded at {f_ft:.4g} Hz; give a resistance that damps it")
    zero = real_stiffness_zero(t, capacitance, circuit, band)
    if math.isfinite(zero):  # Im/Re k~_vr is unbounded there: said, not a number
        f_loss, v_loss = zero, None
    else:
        f_loss, v_loss = circuit_ring_loss_peak(t, capacitance, circuit, band)
        zero = None
    f_b, baseline_db = baseline_peak(p["f_nb"], p["eta_b"], t, band)
    peak_db = decibels_scalar(v_ft) if 0.0 < v_ft < math.inf else None
    h_n = stack.stiffness_factor(t.kappa, t.f_n, capacitance, circuit.impedance(t.f_n))
    k_ring_n = complex(cage.ring_complex_stiffness(t.k_cage, t.k_sc * h_n, t.g))
    return Summary(
        peak_ft_db=peak_db, peak_ft_frequency_hz=float(f_ft),
        baseline_peak_ft_db=baseline_db, baseline_peak_ft_frequency_hz=f_b,
        ft_reduction_db=None if baseline_db is None or peak_db is None
        else baseline_db - peak_db,
        peak_ring_loss_factor=None if v_loss is None else float(v_loss),
        peak_ring_loss_factor_frequency_hz=float(f_loss),
        peak_power_mean_w=float(v_power), peak_power_mean_frequency_hz=float(f_power),
        peak_radial_force_n=float(f_in * v_ft),
        force_transfer_ratio_at_fn=abs(1.0 - float(t.k_cage) / k_ring_n),  # eq 53
        peak_stack_voltage_v=float(v_v), peak_stack_voltage_frequency_hz=float(f_v),
        shunt_resistance_ohm=circuit.resistance, shunt_inductance_h=circuit.inductance,
        shunt_negative_capacitance_f=circuit.negative_capacitance,
        modal_coupling=circuit.modal_coupling, ring_stiffness_zero_hz=zero)


def peak_rows(spectra: dict) -> list[np.ndarray]:
    """``|FT|`` and ``|P_L|/2`` from :func:`driveline_spectra`: the spectra whose maxima the
    summary reports, in that order."""
    return [np.abs(spectra["force_transmissibility"]), spectra["power_mean"]]


def peak_quantities(frequency_hz, tuning: RingTuning, force_in) -> list[np.ndarray]:
    """:func:`peak_rows` at ``frequency_hz`` (:func:`driveline_spectra` without the
    baseline)."""
    return peak_rows(driveline_spectra(frequency_hz, tuning, force_in, baseline=False))


def response_polynomials(t: RingTuning) -> tuple[tuple[complex, ...], float, float]:
    """``D(u)`` (complex coefficients of ``u⁰ … u³``), ``P`` and ``Q``: Table 10 steps 6-8 as
    rational functions of ``u = 2πf·RC``.

    With ``a = 1 − κ²``, eq 20 is ``H = (1 + ju)/(1 + jau)`` and eq 42
    ``k~_vr = (P + jQu)/(1 + jau)`` with ``P = k_cage + G k_sc``, ``Q = a k_cage + G k_sc``.
    Eqs 3-4 then give ``FT = k~_b (P + jQu) / D(u)`` with
    ``D = k~_b P + j k~_b Q u − M (k~_b + P) u² − j M (a k~_b + Q) u³``, ``M = m_s/(RC)²``, and
    eq 53 ``FT·FTR = k~_b G k_sc (1 + ju)/D(u)``, so the power of eq 15 is
    ``|P_L| = κ² (F_in tanφ)² |k~_b|² G² k_sc u² / (RC |D|²)`` and ``|V| = sqrt(R_L |P_L|)``.
    """
    a = 1.0 - float(t.kappa) ** 2
    gk, kc = float(t.g) * float(t.k_sc), float(t.k_cage)
    p, q = kc + gk, a * kc + gk
    kb = complex(t.k_b_complex)
    m = float(t.m_s) / float(t.rc) ** 2
    return (kb * p, 1j * kb * q, -m * (kb + p), -1j * m * (a * kb + q)), p, q


def bracket_samples(t: RingTuning, force_in: float, band: tuple[float, float],
                    grid_spectra: tuple[np.ndarray, dict] | None = None
                    ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Samples that bracket the maxima of :func:`peak_rows` over ``band``: the plot grid's
    (when it has at least :data:`~vibring_core.peaks.COARSE_POINTS` points), else an internal
    log grid's. Returns ``(frequency [Hz], rows)``."""
    if grid_spectra is not None and grid_spectra[0].size >= COARSE_POINTS:
        return grid_spectra[0], peak_rows(grid_spectra[1])
    grid = np.exp(np.linspace(math.log(band[0]), math.log(band[1]), COARSE_POINTS))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        return grid, peak_quantities(grid, t, force_in)


def response_peaks(t: RingTuning, force_in: float, band: tuple[float, float],
                   grid: np.ndarray, rows: list[np.ndarray]
                   ) -> tuple[list[float], list[float]]:
    """Exact maxima of ``|FT|`` and ``|P_L|/2`` over ``band``: ``(frequencies [Hz], values)``.

    Each is a ratio of polynomials in ``u = 2πf·RC`` (:func:`response_polynomials`), whose
    stationary point Newton's method (:func:`~vibring_core.peaks.rational_maximum`) reaches
    from the vertex of the bracketing samples ``grid, rows`` (:func:`bracket_samples`). Where
    it cannot settle (a maximum on the band's edge, a numerically undamped peak) the dense
    numerical search of :func:`~vibring_core.peaks.refine_maxima` decides.
    """
    d, big_p, big_q = response_polynomials(t)
    scale = TWO_PI * float(t.rc)  # u = scale · f
    kb2 = abs(complex(t.k_b_complex)) ** 2
    power_factor = (0.5 * float(t.kappa) ** 2 * (force_in * float(t.tan_phi)) ** 2 * kb2
                    * float(t.g) ** 2 * float(t.k_sc) / float(t.rc))
    shapes = (([big_p * big_p, 0.0, big_q * big_q], lambda r: math.sqrt(kb2 * r)),
              ([0.0, 0.0, 1.0], lambda r: power_factor * r))
    f_peak, v_peak, missed = [0.0, 0.0], [0.0, 0.0], []
    last = grid.size - 1
    for i, ((numerator, value), row) in enumerate(zip(shapes, rows)):
        k = int(row.argmax())
        u = None
        if 0 < k < last:
            vertex = coarse_vertex(grid, row, k)  # Newton's start: the grid's parabola
            start = grid[k] if vertex is None else math.exp(vertex[0])
            u = rational_maximum(numerator, d, scale * start, scale * grid[k - 1],
                                 scale * grid[k + 1])
        if u is not None:
            f_peak[i] = min(max(u / scale, band[0]), band[1])
            u = scale * f_peak[i]
            den = abs(horner(d, u)) ** 2
            if den > 0.0:  # else a (numerically) undamped peak: the dense search bounds it
                v_peak[i] = value(horner(numerator, u) / den)
                if math.isfinite(v_peak[i]):
                    continue
        missed.append(i)
    if missed:
        def evaluate(f, which):
            quantities = peak_quantities(f, t, force_in)
            return np.array([quantities[q][r] for r, q in enumerate(which)])

        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            found = refine_maxima(evaluate, band[0], band[1], 2, (grid, rows))
        for i in missed:
            f_peak[i], v_peak[i] = found[0][i], found[1][i]
            # Polish the dense search's vertex with Newton on the exact ratio, from a bracket
            # the width of its last step (a numerically undamped peak, or a peak just inside
            # a band edge): exact where Newton settles inside the band, else left as found.
            numerator, value = shapes[i]
            f0 = found[0][i]
            lo, hi = max(f0 * (1.0 - 1e-3), band[0]), min(f0 * (1.0 + 1e-3), band[1])
            u = rational_maximum(numerator, d, scale * f0, scale * lo, scale * hi)
            if u is not None and band[0] < u / scale < band[1]:
                den = abs(horner(d, u)) ** 2
                polished = value(horner(numerator, u) / den) if den > 0.0 else math.inf
                if math.isfinite(polished) and polished >= v_peak[i]:
                    f_peak[i], v_peak[i] = u / scale, polished
    return f_peak, v_peak


def baseline_peak(f_nb: float, eta_b: float, t: RingTuning, band: tuple[float, float]
                  ) -> tuple[float, float | None]:
    """Frequency [Hz] and level [dB] of the baseline's (no ring) largest ``|FT_b|`` over
    ``band``; the level is ``None`` when unbounded (``η_b = 0`` with ``f_n,b`` in the band).

    ``|FT_b|² = (1+η²)/((1−r²)²+η²)`` peaks at ``f_n,b`` exactly (or at the nearest edge);
    there its level is ``sqrt(1+η²)/η``, written in dB so that no ``η > 0`` overflows.
    """
    f_b = min(max(f_nb, band[0]), band[1])
    if f_b == f_nb:
        if eta_b == 0.0:
            return f_b, None
        return f_b, 10.0 * math.log10(1.0 + eta_b * eta_b) - decibels_scalar(eta_b)
    level = float(decibels(np.abs(driveline.force_transmissibility(f_b, t.m_s,
                                                                    t.k_b_complex))))
    return f_b, level if math.isfinite(level) else None


def summarise(p: dict, t: RingTuning, band: tuple[float, float],
              grid_spectra: tuple[np.ndarray, dict] | None = None) -> Summary:
    """The summary numbers for the validated inputs ``p``: exact peaks over ``band`` and the
    verdict numbers.

    ``|FT|`` and ``|P_L|/2`` peak where :func:`response_peaks` finds them, bracketed on
    :func:`bracket_samples`; ``|V|`` peaks where ``|P_L|`` does; the ring loss factor's maximum
    is in closed form (:func:`~vibring_core.cage.ring_loss_factor_peak`); the baseline's from
    :func:`baseline_peak`. None of it depends on the grid size.
    """
    capacitance, f_in = p["capacitance"], p["f_in"]
    grid, rows = bracket_samples(t, f_in, band, grid_spectra)
    (f_ft, f_power), (v_ft, v_power) = response_peaks(t, f_in, band, grid, rows)
    f_loss, v_loss = cage.ring_loss_factor_peak(t.k_cage, t.k_sc, t.g, t.kappa, t.rc, *band)
    f_b, baseline_db = baseline_peak(p["f_nb"], p["eta_b"], t, band)
    peak_db = decibels_scalar(v_ft) if 0.0 < v_ft < math.inf else None
    k_ring_n = complex(cage.ring_complex_stiffness(t.k_cage, t.k_sc * t.h_n, t.g))
    voltage = None if capacitance is None else math.sqrt(2.0 * float(t.rc) / capacitance
                                                         * v_power)
    return Summary(
        peak_ft_db=peak_db,
        peak_ft_frequency_hz=float(f_ft),
        baseline_peak_ft_db=baseline_db,
        baseline_peak_ft_frequency_hz=f_b,
        ft_reduction_db=None if baseline_db is None or peak_db is None
        else baseline_db - peak_db,
        peak_ring_loss_factor=float(v_loss),
        peak_ring_loss_factor_frequency_hz=float(f_loss),
        peak_power_mean_w=float(v_power),
        peak_power_mean_frequency_hz=float(f_power),
        peak_radial_force_n=float(f_in * v_ft),
        force_transfer_ratio_at_fn=abs(1.0 - float(t.k_cage) / k_ring_n),  # eq 53
        peak_stack_voltage_v=voltage,
        peak_stack_voltage_frequency_hz=None if capacitance is None else float(f_power),
    )


def peak_stack_force(spectra: Spectra) -> tuple[float, float]:
    """Exact largest stack force amplitude ``|F'|`` over the design's band [Hz, N] (eq 53:
    ``F' = F_in tanφ FT·FTR``, a ratio of polynomials as FT is)."""
    t, p = spectra.tuning, spectra.inputs
    band = (float(spectra.frequency_hz.min()), float(spectra.frequency_hz.max()))
    if spectra.circuit is None:
        d, _, _ = response_polynomials(t)
        c = (p["f_in"] * float(t.tan_phi) * abs(complex(t.k_b_complex)) * float(t.g)
             * float(t.k_sc)) ** 2
        f, v = rational_peak([c, 0.0, c], d, TWO_PI * float(t.rc), *band)
    else:
        polys = circuit_polynomials(t, p["capacitance"], spectra.circuit, p["f_in"])
        f, v = rational_peak(polys.force_num, polys.den, polys.scale, *band,
                             split=spectra.circuit.shunt == "resonant")
    return f, math.sqrt(max(v, 0.0))


def ring_loss_factor_at(spectra: Spectra, frequency_hz: float) -> float:
    """The ring loss factor ``Im/Re k~_vr`` (eqs 20, 42, 50) at one frequency [-]."""
    t, f = spectra.tuning, float(frequency_hz)
    if spectra.circuit is None:
        h = stack.resistive_stiffness_factor(t.kappa, f, t.rc)
    else:
        h = stack.stiffness_factor(t.kappa, f, spectra.inputs["capacitance"],
                                   spectra.circuit.impedance(f))
    k_ring = complex(cage.ring_complex_stiffness(t.k_cage, t.k_sc * h, t.g))
    return k_ring.imag / k_ring.real
