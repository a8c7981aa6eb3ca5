"""Design checks: verdicts on a design against the report's findings and limits.

Each check is a :class:`Check` with ``status`` one of ``pass``, ``warn``, ``fail`` or ``info``,
the measured ``value``, the pass ``limit`` (both in the check's ``unit``, SI), the ``margin``
(how far the value lies inside its limit, in the same unit: negative past it) and a
one-sentence ``message`` that says why, citing the report.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import cage, stack
from .design import Design
from .shunt import negative_capacitance_limit
from .study import Spectra, compute_spectra, peak_stack_force, ring_loss_factor_at
from .units import ENGINEERING, UnitSystem

STATUSES = ("pass", "warn", "fail", "info")

#: Thresholds. Each is sourced or named as the project's choice with its reason; the checks'
#: messages say which.
#: The FT peak may miss the target β·f_n,b by this share [-]: the project's choice, a fifth of
#: the half-power bandwidth (≈ η_vr·f_n ≈ 10 %) of a ring damped as Table 10's.
FREQUENCY_SHIFT_TOLERANCE = 0.02
#: Eq 44's overestimate of eq 43 (Fig. 25: "less than 1 %" above 35°) [-]: the report's.
LINEARIZATION_TOLERANCE = 0.01
#: The stack must carry at least half the force (static FTR = 1 − α, Tables 6-7): below it more
#: force bypasses the stack through the cage than passes through it (the project's reading).
FORCE_TRANSFER_MIN = 0.5
#: The ring's loss factor at the FT peak must be at least this share of its own maximum [-]:
#: the project's choice. Measured on the default design with C 1.6 µF: the resistor at R_L^max
#: gives 0.998, at 0.7× and 1.3× it 0.91 and 0.98, at 0.1× and 10× 0.18 and 0.20.
LOSS_AT_PEAK_MIN = 0.9
#: Fractions of a rating that pass (above: warn; above the rating itself: fail) [-]: the
#: project's choice, a 20 % margin for the spread of parts and of the load.
STACK_FORCE_PASS_FRACTION = 0.8
POWER_PASS_FRACTION = 0.8
VOLTAGE_PASS_FRACTION = 0.8
#: What "derated" means in the checks' messages (said once under every table of them).
DERATING_NOTE = (f"Derated limits: {STACK_FORCE_PASS_FRACTION:.0%} of the stack preload, of the "
                 f"resistor's power rating and of the stack's rated voltage (the project's "
                 "20 % margin for the spread of parts and of the load), and a third of the "
                 "coercive field (soft PZT driven against its poling); above a limit a check "
                 "warns, above the rating itself it fails.")
#: The bipolar field against the poling should stay below this share of the coercive field
#: [-]: a common derating for soft PZT driven against its poling (model-notes, material facts).
COERCIVE_FRACTION = 1.0 / 3.0
#: κ reachable with piezoceramics (the Table 1 stack: 0.72; NCE51 k33 0.72) and with single
#: crystals (PMN-PT ≈ 0.92, Sec. 3.4.4) [-]; below COUPLING_LOW η^max (eq 31) is under 0.05
#: (the project's choice: little damping to gain).
COUPLING_CERAMIC_MAX = 0.75
COUPLING_LOW = 0.3
COUPLING_CRYSTAL_MAX = 0.95
#: Least peak-FT reduction [dB] that counts as a ring worth building (warn below it; a ring
#: that raises peak FT fails): the project's choice, a halving of the transmitted power.
REDUCTION_MIN_DB = 3.0
#: A negative capacitance closer than this margin ``c/(C₀/C) − 1`` to its stability limit
#: warns (the project's choice): a 10 %
#: drift of the stack's capacitance (temperature, ageing) would make it unstable.
NEGATIVE_CAPACITANCE_WARN_MARGIN = 0.1
#: Above this inductance [H] a wound inductor is impractical (size, its own resistance): a
#: synthetic inductor (gyrator, op-amps and a supply) is needed.
INDUCTOR_PASSIVE_MAX_H = 1.0
#: The stack material the realisable_stack check assumes: Noliac NCE51 soft PZT, the Table 1
#: stack's (model-notes, "Material facts"): ε33T = 1850 ε0 [F/m] and s33E = 19e-12 [m²/N].
STACK_PERMITTIVITY = 1850.0 * stack.VACUUM_PERMITTIVITY
STACK_COMPLIANCE = 19e-12
#: How far the layer thickness that C (with h, A) or k_sc·C (with A) implies may lie from the
#: stated one [-]: the project's choice, the ±10 % of a data sheet's ε33T and s33E.
REALISABLE_TOLERANCE = 0.10


#: How a value meets its limit: at most it (``max``), at least it (``min``), or within it
#: either way (``abs``, ``|value| <= limit``).
SENSES = ("max", "min", "abs")


def limit_margin(value, limit, sense):
    """How far ``value`` lies inside ``limit`` [the check's unit]: ``limit − value`` for a
    ``max`` limit, ``value − limit`` for a ``min`` one, ``limit − |value|`` for an ``abs`` one;
    negative past the limit. ``None`` where there is no value or limit to compare. Broadcasts."""
    if value is None or limit is None or sense is None:
        return None
    if sense not in SENSES:
        raise ValueError(f"sense must be one of {', '.join(SENSES)}; got {sense!r}")
    value = np.asarray(value, dtype=float)
    out = {"max": limit - value, "min": value - limit, "abs": limit - np.abs(value)}[sense]
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class Check:
    """One verdict. ``value`` and ``limit`` are ``None`` for an ``info`` check.

    ``sense`` says how ``value`` meets ``limit`` (:data:`SENSES`); ``margin`` is
    :func:`limit_margin` of them unless given (the band's is in Hz, from its edges). An
    unbounded value (the undamped baseline's reduction) has ``value`` and ``margin`` ``None``
    and ``unbounded`` true: it is said, never shown as a number.
    """

    id: str
    status: str
    value: float | None
    limit: float | None
    unit: str
    message: str
    sense: str | None = None
    margin: float | None = None
    unbounded: bool = False
    #: A message that quotes quantities: its text with ``{0}``, ``{1}`` … for them, and the
    #: quantities as ``(value [SI], SI unit, format)``; ``message`` is it in engineering
    #: units, :meth:`message_in` in any (:func:`worded`). ``None``: the message is plain.
    template: str | None = None
    quantities: tuple = ()

    def message_in(self, units: UnitSystem = ENGINEERING) -> str:
        """The message with its quantities in ``units`` (``message`` is the engineering one)."""
        return self.message if self.template is None else worded(self.template,
                                                                 self.quantities, units)

    def __post_init__(self):
        if self.margin is None:
            object.__setattr__(self, "margin", limit_margin(self.value, self.limit, self.sense))
        if self.margin is not None and not math.isfinite(self.margin):
            raise ValueError(f"{self.id}: margin must be finite; got {self.margin!r}")

    @property
    def title(self) -> str:
        """The check's name for people (``id`` is for scripts)."""
        return TITLES.get(self.id, self.id.replace("_", " "))

    def to_dict(self) -> dict:
        out = {k: v for k, v in asdict(self).items() if k not in ("template", "quantities")}
        return {**out, "title": self.title}


def worded(template: str, quantities, units: UnitSystem = ENGINEERING) -> str:
    """``template`` with each ``{i}`` the quantity ``(value [SI], SI unit, format)`` ``i``
    written in ``units`` (``"0.25 mW"``)."""
    return template.format(*(units.text(v, u, f) for v, u, f in quantities))


def _said(id_, status, value, limit, unit, template, quantities, sense=None) -> Check:
    """A :class:`Check` whose message quotes ``quantities`` (see :attr:`Check.template`)."""
    quantities = tuple(quantities)
    return Check(id_, status, value, limit, unit, worded(template, quantities), sense,
                 template=template, quantities=quantities)


#: Check id → its name for people.
TITLES = {
    "reduction": "Vibration reduction",
    "frequency_shift": "Natural frequency on target",
    "frequency_band": "Band holds the resonance",
    "ring_stiffer_than_bearing": "Ring stiffer than bearing",
    "link_angle_linearization": "Linear cage model valid",
    "force_transfer": "Force reaches the stack",
    "loss_factor_tuning": "Damping at the FT peak",
    "radial_load": "Radial load within rating",
    "coupling_realism": "Coupling factor reachable",
    "stack_voltage": "Stack voltage within rating",
    "negative_capacitance_stability": "Negative capacitance stable",
    "inductor_buildability": "Inductor buildable",
    "stack_compression": "Stack stays in compression",
    "depolarising_field": "Field below depolarisation",
    "resistor_power": "Resistor power within rating",
}


def _frequency_shift(p, s: Spectra) -> Check:
    target = s.derived.f_n_target_hz
    achieved = s.summary.peak_ft_frequency_hz
    if s.circuit is not None and s.circuit.shunt == "resonant":
        return Check("frequency_shift", "info", achieved / target - 1.0, None, "-",
                     f"The resonant shunt splits the mode in two; the larger FT peak is at "
                     f"{achieved:.1f} Hz. The target β·f_n,b = {target:.1f} Hz sizes the "
                     "hardware (Table 10 step 3), not where the split peaks land.")
    dev = achieved / target - 1.0
    ok = abs(dev) <= FREQUENCY_SHIFT_TOLERANCE
    msg = (f"The FT peak is at {achieved:.1f} Hz, {dev:+.1%} from the target β·f_n,b = "
           f"{target:.1f} Hz")
    msg += (", within ±2 % (the project's tolerance)." if ok else
            ": the undamped formula of Table 10 step 3 is imprecise for heavily damped rings "
            "(Sec. 3.4.4).")
    return Check("frequency_shift", "pass" if ok else "warn", dev, FREQUENCY_SHIFT_TOLERANCE,
                 "-", msg, "abs")


def _ring_stiffer(p, s: Spectra) -> Check:
    """The ring *as built* (Re k~_vr at f_n, through its links and with its circuit) against
    the bearing; the design's target k_vr,n is said beside it when they differ."""
    built = s.built_ring_stiffness_at_fn
    target = s.derived.k_vr_n_n_per_m / p["k_b"]
    ratio = target if built is None else float(built.real) / p["k_b"]
    ok = ratio >= 1.0
    differs = abs(ratio - target) > 0.005 * target
    exact = ("; with Table 10 step 3 the target k_vr,n/k_b = β²/(1−β²), exactly β ≥ 1/√2 = "
             f"0.707 (β = {p['beta']:.3g})" if p.get("frequency_tuning", "report") == "report"
             and not differs else "")
    intent = f"; target k_vr,n {target:.2f}×" if differs else ""
    msg = (f"The ring as built is {ratio:.2f}× as stiff as the bearing at f_n (Re k̃_vr"
           f"{intent}); Lesson 1 asks for a ring stiffer than the other driveline "
           f"components{exact}" +
           ("." if ok else ", so the natural frequency shift is large (raise β or stiffen "
                           "the links)."))
    return Check("ring_stiffer_than_bearing", "pass" if ok else "warn", ratio, 1.0, "-", msg,
                 "min")


def _linearization(p, s: Spectra) -> Check:
    err = float(cage.linearization_error(np.radians(p["link_angle"]), p["deflection_ratio"]))
    ok = err < LINEARIZATION_TOLERANCE
    msg = (f"Eq 44 overestimates the ring stiffness of eq 43 by {err:.2%} at φ = "
           f"{p['link_angle']:g}° and x/a = {p['deflection_ratio']:g} (k_cage = 0, the worst case"
           " of Fig. 25)" + ("." if ok else "; Fig. 25 shows this above 1 % below about 35°."))
    return Check("link_angle_linearization", "pass" if ok else "warn", err,
                 LINEARIZATION_TOLERANCE, "-", msg, "max")


def _force_transfer(p, s: Spectra) -> Check:
    static = 1.0 - p["alpha"]
    ok = static >= FORCE_TRANSFER_MIN
    msg = (f"The static force-transfer ratio 1 − α is {static:.2f} (Tables 6-7; |FTR| at f_n "
           f"{s.summary.force_transfer_ratio_at_fn:.2f}, eq 53)" +
           (": the stack carries most of the force." if ok else
            ": below 0.5 more force bypasses the stack through the cage than reaches it "
            "(lower α)."))
    return Check("force_transfer", "pass" if ok else "warn", static, FORCE_TRANSFER_MIN, "-",
                 msg, "min")


def _loss_factor_tuning(p, s: Spectra) -> Check:
    if s.circuit is not None and s.circuit.shunt != "resistive":
        return Check("loss_factor_tuning", "info", None, None, "-",
                     f"Not evaluated for the {s.circuit.shunt.replace('_', '-')} shunt: "
                     "(1−α)η^max (eqs 31, 50) bounds a resistive shunt only.")
    peak = s.summary.peak_ring_loss_factor
    f_ft = s.summary.peak_ft_frequency_hz
    at_peak = ring_loss_factor_at(s, f_ft)
    share = at_peak / peak
    ok = share >= LOSS_AT_PEAK_MIN
    msg = (f"At the FT peak ({f_ft:.0f} Hz) the ring loss factor is {at_peak:.4f}, {share:.0%} "
           f"of its maximum {peak:.4f} at {s.summary.peak_ring_loss_factor_frequency_hz:.0f} "
           "Hz (eqs 29, 50)" +
           (": the damping is where the resonance is." if ok else
            ": the damping peaks away from the resonance; the RC of Table 10 step 4 is tuned "
            "to the target f_n, not to where the peak landed (try frequency_tuning 'complex' "
            "or optimal tuning)."))
    return Check("loss_factor_tuning", "pass" if ok else "warn", share, LOSS_AT_PEAK_MIN, "-",
                 msg, "min")


def _radial_load(p, s: Spectra) -> Check:
    """What the bearing carries: the static radial load plus the dynamic amplitude
    ``F_in·max|FT|`` (the ring's peak force). The static part must stay within the nominal
    rating; the sum passes within it, warns within the maximum and fails above it (Table 1's
    rig: 400 N nominal, 845 N maximum, both static specs)."""
    dynamic = s.summary.peak_radial_force_n
    static = p.get("radial_load_static", 0.0)
    load = static + dynamic
    nominal, most = p["radial_load_nominal"], p["radial_load_max"]
    if static > nominal:
        status, tail = "fail", (f"the static {static:g} N alone is above the {nominal:g} N "
                                "nominal rating")
    elif load <= nominal:
        status, tail = "pass", f"within the {nominal:g} N nominal radial load"
    elif load <= most:
        status, tail = "warn", f"above the {nominal:g} N nominal but within the {most:g} N maximum"
    else:
        status, tail = "fail", f"above the {most:g} N maximum radial load"
    parts = (f"The peak ring force F_in·max|FT| is {dynamic:.1f} N" if static == 0.0 else
             f"The bearing carries {static:g} N static + {dynamic:.1f} N dynamic "
             f"(F_in·max|FT|) = {load:.1f} N at peak")
    msg = f"{parts}, {tail} (Table 1's rig: 400 N / 845 N, static specs)."
    return Check("radial_load", status, load, nominal, "N", msg, "max")


def _reduction(p, s: Spectra) -> Check:
    m = s.summary
    if m.ft_reduction_db is None:
        return Check("reduction", "pass", None, REDUCTION_MIN_DB, "dB",
                     f"The baseline peak is unbounded (η_b = 0 with f_n,b in the band); the ring "
                     f"bounds it at {m.peak_ft_db:.2f} dB.", "min", unbounded=True)
    r = m.ft_reduction_db
    if r < 0.0:
        status, tail = "fail", ": the ring makes the vibration worse than no ring (raise κ or " \
                               "lower α; Sec. 3.4.4)."
    elif r < REDUCTION_MIN_DB:
        status, tail = "warn", (f", under {REDUCTION_MIN_DB:g} dB (the project's threshold, half "
                                "the power): little gained for the ring.")
    else:
        status, tail = "pass", "."
    return Check("reduction", status, r, REDUCTION_MIN_DB, "dB",
                 f"Peak FT {m.peak_ft_db:.2f} dB against {m.baseline_peak_ft_db:.2f} dB without "
                 f"the ring: a reduction of {r:.2f} dB{tail}", "min")


def _band(p, s: Spectra) -> Check:
    lo, hi = p["f_min"], p["f_max"]
    target, f_nb = s.derived.f_n_target_hz, p["f_nb"]
    outside = [f"{label} = {f:.1f} Hz" for label, f in (("the target β·f_n,b", target),
                                                         ("f_n,b", f_nb)) if not lo <= f <= hi]
    # The margin: how far the nearer of the two frequencies lies inside the nearer edge [Hz].
    margin = float(min(min(f - lo, hi - f) for f in (target, f_nb)))
    if outside:
        return Check("frequency_band", "warn", None, None, "Hz",
                     f"{' and '.join(outside)} lie outside the band {lo:g}-{hi:g} Hz: the peaks "
                     "shown are the band's edges, not the resonance (widen f_min-f_max).",
                     margin=margin)
    return Check("frequency_band", "pass", None, None, "Hz",
                 f"The band {lo:g}-{hi:g} Hz holds the target β·f_n,b = {target:.1f} Hz and "
                 f"f_n,b = {f_nb:.1f} Hz.", margin=margin)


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
    # The limit that binds: the low one below it, the ceramic ceiling otherwise.
    low = k < COUPLING_LOW
    return Check("coupling_realism", status, k, COUPLING_LOW if low else COUPLING_CERAMIC_MAX,
                 "-", f"κ = {k:.3f} is {tail}", "min" if low else "max")


def _stack_voltage(p, s: Spectra) -> Check:
    if p["capacitance"] is None:
        return Check("stack_voltage", "info", None, None, "V",
                     "Not evaluated: give the stack capacitance C to get R_L^max (eq 30) and the"
                     " stack voltage (eq 14).")
    v = s.summary.peak_stack_voltage_v
    rated = p["rated_voltage"]
    frac = v / rated
    status = "pass" if frac <= VOLTAGE_PASS_FRACTION else "warn" if frac <= 1.0 else "fail"
    # VOLTAGE_PASS_FRACTION: the project's 20 % margin
    circuit = ("R_L^max = " + f"{s.derived.r_l_ohm:.4g} Ω (eqs 14, 30)" if s.circuit is None
               else f"the {s.circuit.shunt.replace('_', '-')} shunt, R = "
                    f"{s.circuit.resistance:.4g} Ω (eq 14)")
    limit = VOLTAGE_PASS_FRACTION * rated
    msg = (f"The peak stack voltage is {v:.1f} V, {frac:.0%} of the {rated:g} V rating (limit "
           f"{limit:g} V: derated), with {circuit}" +
           {"pass": ".", "warn": f"; above the {limit:g} V limit.",
            "fail": "; above the rating: lower F_in or pick a larger stack."}[status])
    return Check("stack_voltage", status, v, limit, "V", msg, "max")


def _negative_capacitance(p, s: Spectra) -> Check:
    """``c = C_n/C`` against the ring's stability limit ``C₀/C``
    (:func:`~vibring_core.shunt.negative_capacitance_limit`, from the closed-loop poles)."""
    t = s.tuning
    c = s.circuit.negative_capacitance / p["capacitance"]
    limit = float(negative_capacitance_limit(t.kappa, t.k_sc, t.k_cage, t.g))
    margin = c / limit - 1.0
    if margin <= 0.0:  # Design refuses such a circuit; spectra built by hand still get this
        status, tail = "fail", ("at or past the stability limit: the circuit drives the "
                                "stack unstable; these spectra are not a response.")
    elif margin < NEGATIVE_CAPACITANCE_WARN_MARGIN:
        status, tail = "warn", (f"only {margin:.1%} of margin: C rising by {margin:.1%} "
                                "(temperature, ageing) or C_n dropping as much makes it "
                                "unstable.")
    else:
        status, tail = "pass", f"a {margin:.0%} margin for a rise of C."
    return Check("negative_capacitance_stability", status, c, limit, "-",
                 f"c = C_n/C = {c:.3f} against this ring's stability limit C₀/C = {limit:.3f} "
                 f"(C₀: the stack's capacitance with the shaft mass free): {tail} The circuit "
                 "is active: it needs a supply.", "min")


def _inductor(p, s: Spectra) -> Check:
    ell = s.circuit.inductance
    ok = ell <= INDUCTOR_PASSIVE_MAX_H
    tail = ("a wound inductor can do it." if ok else
            f"above {INDUCTOR_PASSIVE_MAX_H:g} H a wound inductor is impractical: it needs a "
            "synthetic inductor (gyrator, op-amps and a supply).")
    return Check("inductor_buildability", "pass" if ok else "warn", ell,
                 INDUCTOR_PASSIVE_MAX_H, "H", f"The resonant shunt needs L = {ell:.4g} H: {tail}",
                 "max")


def _stack_compression(p, s: Spectra) -> Check:
    f, force = peak_stack_force(s)
    preload = p["stack_preload"]
    frac = force / preload
    status = ("pass" if frac <= STACK_FORCE_PASS_FRACTION else "warn" if frac <= 1.0
              else "fail")
    limit = STACK_FORCE_PASS_FRACTION * preload
    tail = {"pass": ".", "warn": f"; above the {limit:g} N limit.",
            "fail": ": the stack would go into tension, which multilayer stacks do not survive "
                    "(raise the preload or lower F_in)."}[status]
    return Check("stack_compression", status, force, limit, "N",
                 f"The peak dynamic stack force |F'| is {force:.1f} N at {f:.0f} Hz (eq 53), "
                 f"{frac:.0%} of the {preload:g} N preload (limit {limit:g} N: derated){tail}",
                 "max")


def _depolarising_field(p, s: Spectra) -> Check:
    if p["capacitance"] is None:
        return Check("depolarising_field", "info", None, None, "V/m",
                     "Not evaluated: give the stack capacitance C to get the shunt voltage "
                     "(eq 14).")
    t, coercive = p["layer_thickness"], p["coercive_field"]
    field_ = s.summary.peak_stack_voltage_v / t
    limit = COERCIVE_FRACTION * coercive
    status = "pass" if field_ <= limit else "warn" if field_ <= coercive else "fail"
    tail = {"pass": ".", "warn": ": above the limit, the bipolar shunt voltage works "
                                 "against the poling (depoling risk).",
            "fail": ": above the coercive field, the stack depoles."}[status]
    return _said("depolarising_field", status, field_, limit, "V/m",
                 f"The peak shunt voltage {s.summary.peak_stack_voltage_v:.3g} V over "
                 f"{{0}} layers is {{1}}, {field_ / coercive:.1%} of the {{2}} coercive field "
                 f"(limit {{3}}: derated){tail}",
                 [(t, "m", "g"), (field_, "V/m", ".3g"), (coercive, "V/m", "g"),
                  (limit, "V/m", ".4g")], "max")


def _resistor_power(p, s: Spectra) -> Check:
    power, rating = s.summary.peak_power_mean_w, p["resistor_power_rating"]
    frac = power / rating
    status = "pass" if frac <= POWER_PASS_FRACTION else "warn" if frac <= 1.0 else "fail"
    limit = POWER_PASS_FRACTION * rating
    tail = {"pass": ".", "warn": "; above the {2} limit.",
            "fail": ": above the rating (a larger resistor, or lower F_in)."}[status]
    return _said("resistor_power", status, power, limit, "W",
                 f"The shunt resistor dissipates up to {{0}} mean (eq 15), {frac:.0%} of its "
                 f"{{1}} rating (limit {{2}}: derated){tail}",
                 [(power, "W", ".4g"), (rating, "W", "g"), (limit, "W", "g")], "max")


def stack_layer_thicknesses(capacitance, k_sc, area, height):
    """The layer thickness [m] a multilayer stack of NCE51 (:data:`STACK_PERMITTIVITY`,
    :data:`STACK_COMPLIANCE`) needs for its capacitance and for its stiffness-capacitance
    product (model-notes, "Capacitance from a stack"): n layers of thickness t on area A,
    ``n = h/t``, give ``C = n ε33T A/t`` and ``k_sc = A/(n t s33E)``, so
    ``t_C = sqrt(h ε33T A/C)`` and ``t_kC = A sqrt(ε33T/(s33E k_sc C))`` (from
    ``k_sc·C = A² ε33T/(t² s33E)``). Broadcasts."""
    t_c = np.sqrt(height * STACK_PERMITTIVITY * area / capacitance)
    t_kc = area * np.sqrt(STACK_PERMITTIVITY / (STACK_COMPLIANCE * k_sc * capacitance))
    return t_c, t_kc


def _realisable_stack(p, s: Spectra) -> Check:
    """The stack's C, k_sc (its own, as Table 10 sizes it) and the stated layer thickness,
    face area and height against one another, for NCE51 (:func:`stack_layer_thicknesses`)."""
    if p["capacitance"] is None:
        return Check("realisable_stack", "info", None, None, "-",
                     "Not evaluated: give the stack capacitance C to check that C, k_sc and "
                     "the layer thickness can be built together.")
    t, area, height = p["layer_thickness"], p["stack_area"], p["stack_height"]
    k_sc = (s.derived.k_sc_n_per_m if s.derived.stack_k_sc_n_per_m is None
            else s.derived.stack_k_sc_n_per_m)
    c = p["capacitance"]
    t_c, t_kc = (float(x) for x in stack_layer_thicknesses(c, k_sc, area, height))
    off = max(abs(t_c / t - 1.0), abs(t_kc / t - 1.0))
    ok = off <= REALISABLE_TOLERANCE
    product = area**2 * STACK_PERMITTIVITY / (t**2 * STACK_COMPLIANCE)
    msg = (f"For NCE51 (ε33T 1850 ε0, s33E 19 pm²/N) on A = {{0}}, h = {{1}}: C = {{2}} "
           f"needs {{3}} layers and k_sc·C = {k_sc * c:.3g} N·F/m (k_sc {{4}}) needs {{5}}, "
           f"against the stated t = {{6}} (A²ε33T/(t²s33E) = {product:.3g} there)")
    quantities = [(area, "m²", ".3g"), (height, "m", ".3g"), (c, "F", ".4g"),
                  (t_c, "m", ".3g"), (k_sc, "N/m", ".4g"), (t_kc, "m", ".3g"),
                  (t, "m", ".3g")]
    if ok:
        msg += ": C, k_sc and the stack agree (within 10 %)."
    else:
        fix = ("t" if abs(t_c / t_kc - 1.0) <= REALISABLE_TOLERANCE else
               "C or k_sc (κ, α, β size it), or the stack's A and h")
        msg += (f": they cannot be built together (more than 10 % apart); change {fix}"
                + (" to about {7}." if fix == "t" else "."))
        quantities.append((0.5 * (t_c + t_kc), "m", ".3g"))
    return _said("realisable_stack", "pass" if ok else "warn", off, REALISABLE_TOLERANCE,
                 "-", msg, quantities, "max")


#: Checks that apply to one circuit only.
_CIRCUIT_CHECKS = {"negative_capacitance": (_negative_capacitance,), "resonant": (_inductor,)}

_CHECKS = (_reduction, _frequency_shift, _band, _ring_stiffer, _linearization, _force_transfer,
           _loss_factor_tuning, _radial_load, _coupling, _stack_voltage, _stack_compression,
           _depolarising_field, _resistor_power, _realisable_stack)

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
    return _judge(p, spectra)


def spectra_checks(spectra: Spectra) -> list[Check]:
    """:func:`design_checks` of any evaluated ring (:func:`~vibring_core.study.ring_spectra`):
    the ring as built, judged with the ratings of its ``inputs``."""
    return _judge(spectra.inputs, spectra)


def _judge(p: dict, spectra: Spectra) -> list[Check]:
    extra = () if spectra.circuit is None else _CIRCUIT_CHECKS.get(spectra.circuit.shunt, ())
    return [check(p, spectra) for check in (*_CHECKS, *extra)]


#: Check statuses as small integers (batched results, :class:`vibring_core.design_space.Sweep`).
STATUS_CODES = {"pass": 0, "warn": 1, "fail": 2, "info": 3}
#: Verdicts as small integers: 0 sound, 1 sound with warnings, 2 not sound.
VERDICT_CODES = {v: i for i, v in enumerate(VERDICTS)}


def batch_statuses(inputs: dict, m: dict) -> dict[str, np.ndarray]:
    """The status (:data:`STATUS_CODES`) of every check of :func:`design_checks` for many
    designs at once, from the metrics ``m`` of :func:`vibring_core.batch.batch_summary` (the
    report's circuit) or :func:`vibring_core.batch_circuits.batch_circuit_summary` (any other)
    and the inputs (arrays of one shape, or scalars; ``capacitance`` ``None`` for all or none;
    ``shunt`` one circuit for all).

    The same thresholds as the one-design checks; a property test holds the two equal.
    """
    n = m["peak_ft_db"].shape
    code = STATUS_CODES
    full = lambda value: np.full(n, value, dtype=np.int8)  # noqa: E731
    pick = lambda conditions, values, default: np.select(  # noqa: E731
        conditions, [np.int8(v) for v in values], np.int8(default)).astype(np.int8)
    p = {k: v for k, v in inputs.items()}
    out = {}
    r = m["ft_reduction_db"]
    out["reduction"] = pick([np.isnan(r), r < 0.0, r < REDUCTION_MIN_DB],
                            [code["pass"], code["fail"], code["warn"]], code["pass"])
    shunt = p.get("shunt", "resistive")
    shift = m["peak_ft_frequency_hz"] / m["f_n_target_hz"] - 1.0
    out["frequency_shift"] = (full(code["info"]) if shunt == "resonant" else np.where(
        np.abs(shift) <= FREQUENCY_SHIFT_TOLERANCE, code["pass"], code["warn"]
    ).astype(np.int8))
    lo, hi = p["f_min"], p["f_max"]
    inside = ((lo <= m["f_n_target_hz"]) & (m["f_n_target_hz"] <= hi) & (lo <= p["f_nb"])
              & (p["f_nb"] <= hi))
    out["frequency_band"] = np.where(inside, code["pass"], code["warn"]).astype(np.int8)
    out["ring_stiffer_than_bearing"] = np.where(m["k_vr_built_n_per_m"] / p["k_b"] >= 1.0,
                                                code["pass"], code["warn"]).astype(np.int8)
    err = cage.linearization_error(np.radians(p["link_angle"]), p["deflection_ratio"])
    out["link_angle_linearization"] = np.where(
        np.broadcast_to(err, n) < LINEARIZATION_TOLERANCE, code["pass"], code["warn"]
    ).astype(np.int8)
    out["force_transfer"] = np.where(np.broadcast_to(1.0 - np.asarray(p["alpha"]), n)
                                     >= FORCE_TRANSFER_MIN, code["pass"], code["warn"]
                                     ).astype(np.int8)
    with np.errstate(divide="ignore", invalid="ignore"):  # a ring without loss: 0/0
        share = m["ring_loss_factor_at_peak_ft"] / m["peak_ring_loss_factor"]
    out["loss_factor_tuning"] = (full(code["info"]) if shunt != "resistive" else np.where(
        share >= LOSS_AT_PEAK_MIN, code["pass"], code["warn"]).astype(np.int8))
    static = np.broadcast_to(np.asarray(p.get("radial_load_static", 0.0), dtype=float), n)
    load = static + m["peak_radial_force_n"]
    out["radial_load"] = pick([static > p["radial_load_nominal"], load <= p["radial_load_nominal"],
                               load <= p["radial_load_max"]],
                              [code["fail"], code["pass"], code["warn"]], code["fail"])
    k = np.broadcast_to(p["kappa"], n)
    out["coupling_realism"] = pick([k < COUPLING_LOW, k <= COUPLING_CERAMIC_MAX,
                                    k <= COUPLING_CRYSTAL_MAX],
                                   [code["warn"], code["pass"], code["warn"]], code["fail"])
    if p.get("capacitance") is None:
        out["realisable_stack"] = full(code["info"])
    else:
        t = np.asarray(p["layer_thickness"], dtype=float)
        t_c, t_kc = stack_layer_thicknesses(p["capacitance"], m["stack_k_sc_n_per_m"],
                                            p["stack_area"], p["stack_height"])
        off = np.maximum(np.abs(t_c / t - 1.0), np.abs(t_kc / t - 1.0))
        out["realisable_stack"] = np.where(np.broadcast_to(off, n) <= REALISABLE_TOLERANCE,
                                           code["pass"], code["warn"]).astype(np.int8)
    if p.get("capacitance") is None:
        out["stack_voltage"] = full(code["info"])
        out["depolarising_field"] = full(code["info"])
    else:
        frac = m["peak_stack_voltage_v"] / p["rated_voltage"]
        out["stack_voltage"] = pick([frac <= VOLTAGE_PASS_FRACTION, frac <= 1.0],
                                    [code["pass"], code["warn"]], code["fail"])
        field_ = m["peak_stack_voltage_v"] / p["layer_thickness"]
        out["depolarising_field"] = pick(
            [field_ <= COERCIVE_FRACTION * p["coercive_field"], field_ <= p["coercive_field"]],
            [code["pass"], code["warn"]], code["fail"])
    frac = m["peak_stack_force_n"] / p["stack_preload"]
    out["stack_compression"] = pick([frac <= STACK_FORCE_PASS_FRACTION, frac <= 1.0],
                                    [code["pass"], code["warn"]], code["fail"])
    frac = m["peak_power_mean_w"] / p["resistor_power_rating"]
    out["resistor_power"] = pick([frac <= POWER_PASS_FRACTION, frac <= 1.0],
                                 [code["pass"], code["warn"]], code["fail"])
    if shunt == "resonant":
        out["inductor_buildability"] = np.where(
            m["shunt_inductance_h"] <= INDUCTOR_PASSIVE_MAX_H, code["pass"], code["warn"]
        ).astype(np.int8)
    elif shunt == "negative_capacitance":
        margin = (m["shunt_negative_capacitance_f"] / p["capacitance"]
                  / m["negative_capacitance_limit"] - 1.0)
        out["negative_capacitance_stability"] = pick(
            [margin <= 0.0, margin < NEGATIVE_CAPACITANCE_WARN_MARGIN],
            [code["fail"], code["warn"]], code["pass"])
    return out


def batch_verdict(statuses: dict[str, np.ndarray]) -> np.ndarray:
    """:func:`verdict` of batched statuses, as :data:`VERDICT_CODES`."""
    stacked = np.stack(list(statuses.values()))
    fail = (stacked == STATUS_CODES["fail"]).any(axis=0)
    warn = (stacked == STATUS_CODES["warn"]).any(axis=0)
    return np.where(fail, 2, np.where(warn, 1, 0)).astype(np.int8)
