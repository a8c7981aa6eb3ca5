"""Design checks: verdicts on a design against the report's findings and limits.

Each check is a :class:`Check` with ``status`` one of ``pass``, ``warn``, ``fail`` or ``info``,
the measured ``value``, the pass ``limit`` (both in the check's ``unit``, SI) and a one-sentence
``message`` that says why, citing the report.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import cage
from .design import Design
from .study import Spectra, compute_spectra

STATUSES = ("pass", "warn", "fail", "info")

#: Thresholds (report references in the messages).
FREQUENCY_SHIFT_TOLERANCE = 0.02
LINEARIZATION_TOLERANCE = 0.01
FORCE_TRANSFER_MIN = 0.7
LOSS_FACTOR_TOLERANCE = 0.01
RADIAL_LOAD_NOMINAL_N = 400.0
RADIAL_LOAD_MAX_N = 845.0
COUPLING_CERAMIC_MAX = 0.75
COUPLING_LOW = 0.3
#: Least peak-FT reduction [dB] that counts as a ring worth building (warn below it; a ring
#: that raises peak FT fails).
REDUCTION_MIN_DB = 3.0
COUPLING_CRYSTAL_MAX = 0.95
VOLTAGE_PASS_FRACTION = 0.8
#: A negative capacitance closer than this margin ``c − 1`` to its stability limit warns: a 10 %
#: drift of the stack's capacitance (temperature, ageing) would make it unstable.
NEGATIVE_CAPACITANCE_WARN_MARGIN = 0.1
#: Above this inductance [H] a wound inductor is impractical (size, its own resistance): a
#: synthetic inductor (gyrator, op-amps and a supply) is needed.
INDUCTOR_PASSIVE_MAX_H = 1.0


@dataclass(frozen=True)
class Check:
    """One verdict. ``value`` and ``limit`` are ``None`` for an ``info`` check."""

    id: str
    status: str
    value: float | None
    limit: float | None
    unit: str
    message: str

    @property
    def title(self) -> str:
        """The check's name for people (``id`` is for scripts)."""
        return TITLES.get(self.id, self.id.replace("_", " "))

    def to_dict(self) -> dict:
        return {**asdict(self), "title": self.title}


#: Check id → its name for people.
TITLES = {
    "reduction": "Vibration reduction",
    "frequency_shift": "Natural frequency on target",
    "frequency_band": "Band holds the resonance",
    "ring_stiffer_than_bearing": "Ring stiffer than bearing",
    "link_angle_linearization": "Linear cage model valid",
    "force_transfer": "Force reaches the stack",
    "loss_factor_tuning": "Shunt tuned to f_n",
    "radial_load": "Radial load within rating",
    "coupling_realism": "Coupling factor reachable",
    "stack_voltage": "Stack voltage within rating",
    "negative_capacitance_stability": "Negative capacitance stable",
    "inductor_buildability": "Inductor buildable",
}


def _frequency_shift(p, s: Spectra) -> Check:
    target = s.derived.f_n_target_hz
    achieved = s.summary.peak_ft_frequency_hz
    dev = achieved / target - 1.0
    ok = abs(dev) <= FREQUENCY_SHIFT_TOLERANCE
    msg = (f"The FT peak is at {achieved:.1f} Hz, {dev:+.1%} from the target β·f_n,b = "
           f"{target:.1f} Hz")
    msg += (", within ±2 %." if ok else
            ": the undamped formula of Table 10 step 3 is imprecise for heavily damped rings "
            "(Sec. 3.4.4).")
    return Check("frequency_shift", "pass" if ok else "warn", dev, FREQUENCY_SHIFT_TOLERANCE,
                 "-", msg)


def _ring_stiffer(p, s: Spectra) -> Check:
    ratio = s.derived.k_vr_n_n_per_m / p["k_b"]
    ok = ratio >= 1.0
    msg = (f"The ring is {ratio:.2f}× as stiff as the bearing at f_n; Lesson 1 asks for a ring "
           "stiffer than the other driveline components" +
           ("." if ok else ", so the natural frequency shift is large (raise β)."))
    return Check("ring_stiffer_than_bearing", "pass" if ok else "warn", ratio, 1.0, "-", msg)


def _linearization(p, s: Spectra) -> Check:
    err = float(cage.linearization_error(np.radians(p["link_angle"]), p["deflection_ratio"]))
    ok = err < LINEARIZATION_TOLERANCE
    msg = (f"Eq 44 overestimates the ring stiffness of eq 43 by {err:.2%} at φ = "
           f"{p['link_angle']:g}° and x/a = {p['deflection_ratio']:g} (k_cage = 0, the worst case"
           " of Fig. 25)" + ("." if ok else "; Fig. 25 shows this above 1 % below about 35°."))
    return Check("link_angle_linearization", "pass" if ok else "warn", err,
                 LINEARIZATION_TOLERANCE, "-", msg)


def _force_transfer(p, s: Spectra) -> Check:
    ftr = s.summary.force_transfer_ratio_at_fn
    ok = ftr >= FORCE_TRANSFER_MIN
    msg = (f"|FTR| at f_n is {ftr:.2f} (eq 53)" +
           ("; the cage passes most of the force to the stack." if ok else
            ", below 0.7: the cage shunts the force around the stack (lower α, eq 53)."))
    return Check("force_transfer", "pass" if ok else "warn", ftr, FORCE_TRANSFER_MIN, "-", msg)


def _loss_factor_tuning(p, s: Spectra) -> Check:
    if s.circuit is not None and s.circuit.shunt != "resistive":
        return Check("loss_factor_tuning", "info", None, None, "-",
                     f"Not evaluated for the {s.circuit.shunt.replace('_', '-')} shunt: "
                     "(1−α)η^max (eqs 31, 50) bounds a resistive shunt only.")
    expected = s.derived.eta_vr_max
    peak = s.summary.peak_ring_loss_factor
    f_peak = s.summary.peak_ring_loss_factor_frequency_hz
    dev = peak / expected - 1.0
    ok = abs(dev) <= LOSS_FACTOR_TOLERANCE
    msg = (f"The ring loss factor peaks at {peak:.4f} ({f_peak:.0f} Hz), {dev:+.2%} from "
           f"(1−α)η^max = {expected:.4f} at f_n = {s.derived.f_n_target_hz:.0f} Hz (eqs 31, 50)")
    msg += ("." if ok else "; eq 50 holds only at f_n, where α is fixed, so the shunt tuning of "
            "Table 10 step 4 no longer gives the peak.")
    return Check("loss_factor_tuning", "pass" if ok else "warn", dev, LOSS_FACTOR_TOLERANCE,
                 "-", msg)


def _radial_load(p, s: Spectra) -> Check:
    load = s.summary.peak_radial_force_n
    if load <= RADIAL_LOAD_NOMINAL_N:
        status, tail = "pass", "within the 400 N nominal radial load of Table 1."
    elif load <= RADIAL_LOAD_MAX_N:
        status, tail = "warn", "above the 400 N nominal but within the 845 N maximum of Table 1."
    else:
        status, tail = "fail", "above the 845 N maximum radial load of Table 1."
    msg = f"The peak ring force F_in·max|FT| is {load:.1f} N, {tail}"
    return Check("radial_load", status, load, RADIAL_LOAD_NOMINAL_N, "N", msg)


def _reduction(p, s: Spectra) -> Check:
    m = s.summary
    if m.ft_reduction_db is None:
        return Check("reduction", "pass", None, REDUCTION_MIN_DB, "dB",
                     f"The baseline peak is unbounded (η_b = 0 with f_n,b in the band); the ring "
                     f"bounds it at {m.peak_ft_db:.2f} dB.")
    r = m.ft_reduction_db
    if r < 0.0:
        status, tail = "fail", ": the ring makes the vibration worse than no ring (raise κ or " \
                               "lower α; Sec. 3.4.4)."
    elif r < REDUCTION_MIN_DB:
        status, tail = "warn", f", under {REDUCTION_MIN_DB:g} dB: little gained for the ring."
    else:
        status, tail = "pass", "."
    return Check("reduction", status, r, REDUCTION_MIN_DB, "dB",
                 f"Peak FT {m.peak_ft_db:.2f} dB against {m.baseline_peak_ft_db:.2f} dB without "
                 f"the ring: a reduction of {r:.2f} dB{tail}")


def _band(p, s: Spectra) -> Check:
    lo, hi = p["f_min"], p["f_max"]
    target, f_nb = s.derived.f_n_target_hz, p["f_nb"]
    outside = [f"{label} = {f:.1f} Hz" for label, f in (("the target β·f_n,b", target),
                                                         ("f_n,b", f_nb)) if not lo <= f <= hi]
    if outside:
        return Check("frequency_band", "warn", None, None, "Hz",
                     f"{' and '.join(outside)} lie outside the band {lo:g}-{hi:g} Hz: the peaks "
                     "shown are the band's edges, not the resonance (widen f_min-f_max).")
    return Check("frequency_band", "pass", None, None, "Hz",
                 f"The band {lo:g}-{hi:g} Hz holds the target β·f_n,b = {target:.1f} Hz and "
                 f"f_n,b = {f_nb:.1f} Hz.")


def _coupling(p, s: Spectra) -> Check:
    k = p["kappa"]
    if k < COUPLING_LOW:
        status, tail = "warn", (f"low: below {COUPLING_LOW:g} the shunt damps little "
                                "(η^max = κ²/(2√(1−κ²)), eq 31); piezoceramic stacks reach 0.72.")
    elif k <= COUPLING_CERAMIC_MAX:
        status, tail = "pass", "reachable with piezoceramic stacks (Table 1 stack: 0.72)."
    elif k <= COUPLING_CRYSTAL_MAX:
        status, tail = "warn", ("above piezoceramics: a single-crystal stack is needed "
                                "(Sec. 3.4.4, PMN-PT ≈ 0.92).")
    else:
        status, tail = "fail", "above what any stack material offers (single crystal ≤ 0.95)."
    return Check("coupling_realism", status, k, COUPLING_CERAMIC_MAX, "-",
                 f"κ = {k:.3f} is {tail}")


def _stack_voltage(p, s: Spectra) -> Check:
    if p["capacitance"] is None:
        return Check("stack_voltage", "info", None, None, "V",
                     "Not evaluated: give the stack capacitance C to get R_L^max (eq 30) and the"
                     " stack voltage (eq 14).")
    v = s.summary.peak_stack_voltage_v
    rated = p["rated_voltage"]
    frac = v / rated
    status = "pass" if frac <= VOLTAGE_PASS_FRACTION else "warn" if frac <= 1.0 else "fail"
    circuit = ("R_L^max = " + f"{s.derived.r_l_ohm:.4g} Ω (eqs 14, 30)" if s.circuit is None
               else f"the {s.circuit.shunt.replace('_', '-')} shunt, R = "
                    f"{s.circuit.resistance:.4g} Ω (eq 14)")
    msg = (f"The peak stack voltage is {v:.1f} V, {frac:.0%} of the {rated:g} V rating, with "
           f"{circuit}" +
           {"pass": ".", "warn": "; above 80 % of the rating.",
            "fail": "; above the rating: lower F_in or pick a larger stack."}[status])
    return Check("stack_voltage", status, v, VOLTAGE_PASS_FRACTION * rated, "V", msg)


def _negative_capacitance(p, s: Spectra) -> Check:
    c = s.circuit.negative_capacitance / p["capacitance"]
    margin = c - 1.0
    if margin <= 0.0:  # Design refuses such a circuit; spectra built by hand still get this
        status, tail = "fail", ("at or past the stability limit c = 1: the circuit drives the "
                                "stack unstable; these spectra are not a response.")
    elif margin < NEGATIVE_CAPACITANCE_WARN_MARGIN:
        status, tail = "warn", (f"a {margin:.1%} margin: a {margin:.0%} drop of C (temperature, "
                                "ageing) makes it unstable.")
    else:
        status, tail = "pass", f"a {margin:.0%} margin to the stability limit c = 1."
    return Check("negative_capacitance_stability", status, c, 1.0, "-",
                 f"c = C_n/C = {c:.3f} (series −C_n, stable for c > 1; de Marneffe & Preumont "
                 f"2008): {tail} The circuit is active: it needs a supply.")


def _inductor(p, s: Spectra) -> Check:
    ell = s.circuit.inductance
    ok = ell <= INDUCTOR_PASSIVE_MAX_H
    tail = ("a wound inductor can do it." if ok else
            f"above {INDUCTOR_PASSIVE_MAX_H:g} H a wound inductor is impractical: it needs a "
            "synthetic inductor (gyrator, op-amps and a supply).")
    return Check("inductor_buildability", "pass" if ok else "warn", ell,
                 INDUCTOR_PASSIVE_MAX_H, "H", f"The resonant shunt needs L = {ell:.4g} H: {tail}")


#: Checks that apply to one circuit only.
_CIRCUIT_CHECKS = {"negative_capacitance": (_negative_capacitance,), "resonant": (_inductor,)}

_CHECKS = (_reduction, _frequency_shift, _band, _ring_stiffer, _linearization, _force_transfer,
           _loss_factor_tuning, _radial_load, _coupling, _stack_voltage)

#: The overall verdict of a set of checks: any fail, else any warn, else sound.
VERDICTS = ("sound", "sound with warnings", "not sound")
#: The check status each verdict is shown like (its badge colours).
VERDICT_STATUS = {"sound": "pass", "sound with warnings": "warn", "not sound": "fail"}


def verdict(checks: list[Check]) -> str:
    """``"not sound"`` if any check fails, ``"sound with warnings"`` if any warns, else
    ``"sound"`` (info checks do not count)."""
    statuses = {c.status for c in checks}
    return "not sound" if "fail" in statuses else (
        "sound with warnings" if "warn" in statuses else "sound")


def design_checks(design: Design, spectra: Spectra | None = None) -> list[Check]:
    """All design checks, in a fixed order.

    Parameters
    ----------
    design : Design
        The design.
    spectra : Spectra, optional
        ``compute_spectra(design)``, to avoid computing it again; it must belong to ``design``.

    Returns
    -------
    list of Check
    """
    p = design.validate()
    if spectra is None:
        spectra = compute_spectra(design)
    extra = () if spectra.circuit is None else _CIRCUIT_CHECKS.get(spectra.circuit.shunt, ())
    return [check(p, spectra) for check in (*_CHECKS, *extra)]
