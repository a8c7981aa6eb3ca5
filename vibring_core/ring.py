"""The ring as built and the driveline it sits in: hardware given by its parts.

A :class:`~vibring_core.Design` is the *intent*: targets (κ, α, β, the link angle, …) from
which Table 10 steps 2-5 derive a ring. A :class:`Ring` is the *hardware*: the cage stiffness,
the stack's own short-circuit stiffness, coupling and capacitance, the link angle and blocking
stiffness, the shunt circuit and its part values, as a data sheet, a drawing or a load-frame
test gives them. A :class:`Driveline` is the bearing, the shaft and the input force.
:func:`build` gives the ring and driveline a design derives; a ring can equally be written down
directly. :func:`~vibring_core.study.ring_spectra` evaluates any ring in any driveline; the
design's own study (:func:`~vibring_core.study.compute_spectra`) is :func:`build` followed by it.

Units are SI throughout (the link angle in degrees, as the report gives it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from . import cage, driveline, stack
from .circuit import Circuit, mode_coupling, rule_circuit
from .shunt import SHUNTS, negative_capacitance_limit
from .sizing import RingTuning, tune_ring
from .units import TWO_PI
from .validation import check_scalar, format_range

CLOSED = (True, True)

#: The range each part may take: name → (low, high, inclusive, unit, meaning). The parts a
#: design states (κ, φ, C, k_bl, x/a and the driveline) have the design's bounds, so every
#: design builds a valid ring; the parts Table 10 derives (k_sc, k_cage and the circuit's R, L,
#: C_n) need only be positive and finite (``None`` stands for no upper bound).
PART_RANGES = {
    "kappa": (1e-3, 0.999, CLOSED, "-", "the stack's own coupling factor κ (eqs 18-19)"),
    "k_sc": (0.0, None, (False, False), "N/m",
             "the stack's own short-circuit stiffness k_sc (eq 12)"),
    "k_cage": (0.0, None, (True, False), "N/m", "the cage's radial stiffness k_cage (eq 42)"),
    "link_angle": (0.1, 89.9, CLOSED, "deg", "the unloaded link angle φ (eqs 32-44)"),
    "capacitance": (1e-12, 1.0, CLOSED, "F", "the free stack capacitance C (eq 10)"),
    "resistance": (0.0, None, (True, False), "Ω", "the shunt resistance R (eq 20)"),
    "inductance": (0.0, None, (False, False), "H", "the resonant shunt's inductance L"),
    "negative_capacitance": (0.0, None, (False, False), "F",
                             "the magnitude C_n of the series −C_n"),
    "time_constant": (0.0, None, (False, False), "s",
                      "the resistive shunt's time constant R·C (the report's R_L^max)"),
    "link_stiffness": (1e3, 1e13, CLOSED, "N/m", "the links' blocking stiffness k_bl (Table 8)"),
    "deflection_ratio": (1e-6, 0.1, CLOSED, "-", "the deflection ratio x/a (eq 43, Fig. 25)"),
    "k_b": (1.0, 1e13, CLOSED, "N/m", "the bearing stiffness k_b (eq 1)"),
    "f_nb": (0.1, 1e6, CLOSED, "Hz", "the baseline natural frequency f_n,b"),
    "eta_b": (0.0, 1.0, CLOSED, "-", "the bearing loss factor η_b (eq 1)"),
    "f_in": (1e-6, 1e6, CLOSED, "N", "the input force amplitude F_in (eq 4)"),
}

#: The design inputs a ring given by its parts replaces (its parts, its circuit, or the
#: targets Table 10 would size it from): with a ring, these are the ring's, not settings.
DESIGN_INPUTS_REPLACED = ("kappa", "alpha", "beta", "link_angle", "link_stiffness",
                          "deflection_ratio", "capacitance", "shunt", "shunt_tuning",
                          "resistance", "inductance", "negative_capacitance",
                          "frequency_tuning")
#: The design inputs that are the driveline (:class:`Driveline`'s fields).
DRIVELINE_INPUTS = ("k_b", "f_nb", "eta_b", "f_in")

#: The part values each circuit has besides the stack capacitance.
CIRCUIT_PARTS = {"resistive": ("resistance",), "resonant": ("resistance", "inductance"),
                 "negative_capacitance": ("resistance", "negative_capacitance")}


def _check(name: str, value, optional: bool = False):
    low, high, inclusive, unit, _ = PART_RANGES[name]
    if value is None:
        if optional:
            return None
        raise ValueError(f"{name} must be a number in {format_range(low, high, inclusive)} "
                         f"{unit}; got None")
    return check_scalar(name, value, low, high, inclusive)


def _from_dict(cls, data, what: str):
    if not isinstance(data, dict):
        raise ValueError(f"{what} must be a JSON object of its parts; got {type(data).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(str(k) for k in data if k not in known)
    if unknown:
        shown = ", ".join(repr(k[:40]) for k in unknown[:3])
        raise ValueError(f"{what} has no part {shown}; its parts are {', '.join(sorted(known))}")
    from dataclasses import MISSING

    missing = [f.name for f in fields(cls) if f.default is MISSING and f.name not in data]
    if missing:
        needs = "; ".join(f"{n} [{PART_RANGES[n][3]}], {PART_RANGES[n][4]}" for n in missing)
        raise ValueError(f"{what} needs {needs}")
    return cls(**data)


@dataclass(frozen=True)
class Driveline:
    """The baseline driveline (eqs 1-4): bearing stiffness ``k_b`` [N/m], baseline natural
    frequency ``f_nb`` [Hz] (which sets the shaft mass ``m_s = k_b/(2πf_n,b)²``), bearing loss
    factor ``eta_b`` [-] and input force amplitude ``f_in`` [N]."""

    k_b: float = 1e8
    f_nb: float = 1000.0
    eta_b: float = 0.01
    f_in: float = 10.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _check(f.name, getattr(self, f.name)))

    @property
    def shaft_mass(self) -> float:
        """``m_s = k_b/(2πf_n,b)²`` [kg] (eq 2)."""
        return float(driveline.shaft_mass(self.k_b, self.f_nb))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data) -> "Driveline":
        """A driveline from :meth:`to_dict`'s keys (SI); ``ValueError`` names a wrong key or
        value."""
        return _from_dict(cls, data, "driveline")


@dataclass(frozen=True)
class Ring:
    """A vibration ring given by its parts (SI units; the link angle in degrees).

    Attributes
    ----------
    kappa : float
        The stack's own coupling factor κ [-] (eqs 18-19), before any link compliance.
    k_sc : float
        The stack's own short-circuit stiffness [N/m] (eq 12).
    k_cage : float
        The cage's radial stiffness [N/m] (eq 42; 0 for a ring without a cage spring).
    link_angle : float
        The unloaded link angle φ [deg] (eqs 32-44).
    capacitance : float, optional
        The free stack capacitance C [F] (eq 10). Needed by every circuit but a resistor given
        by its time constant.
    shunt : {"resistive", "resonant", "negative_capacitance"}
        The shunt circuit (eq 20; model-notes, "Shunt circuits").
    resistance, inductance, negative_capacitance : float, optional
        The circuit's parts: R [Ω] (every circuit), L [H] (resonant), the magnitude C_n [F] of
        the series −C_n (negative capacitance). A part the circuit does not have is refused.
    time_constant : float, optional
        A resistive shunt given by ``R·C`` [s] instead of R: the report's design (the resistor
        at ``R_L^max = RC/C``, eq 30), whose C may be unstated.
    link_stiffness : float, optional
        The links' blocking stiffness k_bl [N/m] in series with the stack (Sec. 3.3.2,
        Table 8); ``None`` for rigid links.
    deflection_ratio : float
        The deflection ratio x/a at which the eq 43 linearisation is checked [-] (Fig. 25).

    Raises
    ------
    ValueError
        A part outside its range, missing, or not used by the circuit (message names it); a
        negative capacitance past the ring's stability limit.
    """

    kappa: float
    k_sc: float
    k_cage: float
    link_angle: float = 45.0
    capacitance: float | None = None
    shunt: str = "resistive"
    resistance: float | None = None
    inductance: float | None = None
    negative_capacitance: float | None = None
    time_constant: float | None = None
    link_stiffness: float | None = None
    deflection_ratio: float = 0.002

    def __post_init__(self):
        if self.shunt not in SHUNTS:
            shown = repr(self.shunt)[:40]
            raise ValueError(f"shunt must be one of {', '.join(map(repr, SHUNTS))}; "
                             f"got {shown}")
        for name in ("kappa", "k_sc", "k_cage", "link_angle", "deflection_ratio"):
            object.__setattr__(self, name, _check(name, getattr(self, name)))
        for name in ("capacitance", "resistance", "inductance", "negative_capacitance",
                     "time_constant", "link_stiffness"):
            object.__setattr__(self, name, _check(name, getattr(self, name), optional=True))
        parts = CIRCUIT_PARTS[self.shunt]
        for name in ("inductance", "negative_capacitance"):
            if getattr(self, name) is not None and name not in parts:
                users = [k.replace("_", "-") for k, v in CIRCUIT_PARTS.items() if name in v]
                raise ValueError(f"{name} is a part of the {users[0]} shunt; this ring's "
                                 f"{self.shunt.replace('_', '-')} shunt has none (leave it "
                                 f"out)")
        if self.time_constant is not None:
            if self.shunt != "resistive" or self.resistance is not None:
                raise ValueError("time_constant gives a resistive shunt without its "
                                 "resistance: give either resistance (with capacitance) or "
                                 "time_constant, for the resistive shunt only")
            return
        if self.capacitance is None:
            low, high = PART_RANGES["capacitance"][:2]
            raise ValueError(f"capacitance is needed by the {self.shunt.replace('_', '-')} "
                             f"shunt: give the stack capacitance C in [{low:g}, {high:g}] F "
                             f"(or a resistive shunt's time_constant); got None")
        for name in parts:
            if getattr(self, name) is None:
                low, high, inclusive, unit, meaning = PART_RANGES[name]
                raise ValueError(f"{name} is needed by the {self.shunt.replace('_', '-')} "
                                 f"shunt: give {meaning} in "
                                 f"{format_range(low, high, inclusive)} {unit}; got None")
        if self.shunt == "negative_capacitance":
            kappa, k_sc = self.stack_as_seen()
            limit = float(negative_capacitance_limit(kappa, k_sc, self.k_cage, self.g))
            if not self.negative_capacitance > limit * self.capacitance:
                low = limit * self.capacitance
                raise ValueError(
                    f"negative_capacitance must be greater than C₀ = {limit:.4g}·C = "
                    f"{low:.4g} F, in ({low:.4g}, 1] F: past it the series −C_n makes this "
                    f"ring unstable; got {self.negative_capacitance:g}")

    @property
    def g(self) -> float:
        """The eq 44 factor ``G`` of the link angle [-]."""
        return float(cage.g_linear(math.radians(self.link_angle)))

    def stack_as_seen(self) -> tuple[float, float]:
        """``(κ_eff, k_sc,eff)``: the stack seen through its links [-, N/m]
        (:func:`~vibring_core.cage.link_compliance`); the stack's own with rigid links."""
        if self.link_stiffness is None:
            return self.kappa, self.k_sc
        kappa, k_sc = cage.link_compliance(self.kappa, self.k_sc, self.link_stiffness)
        return float(kappa), float(k_sc)

    @property
    def resistor(self) -> float | None:
        """The resistor R [Ω]: as given, or ``R·C/C``; ``None`` without a capacitance."""
        if self.resistance is not None:
            return self.resistance
        return None if self.capacitance is None else self.time_constant / self.capacitance

    @property
    def rc(self) -> float | None:
        """The resistor's time constant ``R·C`` [s] (any circuit: its resistor on the free
        stack capacitance)."""
        if self.time_constant is not None:
            return self.time_constant
        return self.resistance * self.capacitance

    def circuit(self, tuning: str = "as built", modal_coupling: float | None = None
                ) -> Circuit | None:
        """The shunt as a :class:`~vibring_core.circuit.Circuit`; ``None`` for a resistor given
        by its time constant (evaluated by the report's closed forms in ``R·C``)."""
        if self.time_constant is not None:
            return None
        return Circuit(self.shunt, tuning, self.resistance, self.inductance,
                       self.negative_capacitance, modal_coupling)

    def to_dict(self) -> dict:
        """The parts (SI), leaving out the ones this ring does not have."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    @classmethod
    def from_dict(cls, data) -> "Ring":
        """A ring from :meth:`to_dict`'s keys (SI); ``ValueError`` names a wrong key or
        value."""
        return _from_dict(cls, data, "ring")


def constants(ring: Ring, line: Driveline, reference_hz: float) -> RingTuning:
    """The ring as built in the driveline as the :class:`~vibring_core.sizing.RingTuning`
    constants that Table 10 steps 6-8 use: the stack seen through its links, the resistor's
    ``R·C``, ``H`` at ``reference_hz`` (the frequency where the force transfer and the ring's
    stiffness are stated; a design's target ``f_n``). ``k_vr_n`` and ``k_n`` are the ring's
    as built there: ``Re k~_vr`` and ``Re k~`` (any circuit)."""
    kappa, k_sc = ring.stack_as_seen()
    g = ring.g
    rc = ring.rc
    f_n = float(reference_hz)
    circuit = ring.circuit()
    if circuit is None:
        h_n = stack.resistive_stiffness_factor(kappa, f_n, rc)
    else:
        h_n = stack.stiffness_factor(kappa, f_n, ring.capacitance, circuit.impedance(f_n))
    eta_max = stack.max_loss_factor(kappa)
    k_n = k_sc * h_n.real
    alpha = ring.k_cage / (ring.k_cage + g * k_n) if ring.k_cage + g * k_n > 0.0 else 0.0
    phi = math.radians(ring.link_angle)
    own = ({} if ring.link_stiffness is None else
           {"stack_kappa": ring.kappa, "stack_k_sc": ring.k_sc})
    return RingTuning(
        m_s=driveline.shaft_mass(line.k_b, line.f_nb), f_n=f_n,
        k_vr_n=ring.k_cage + g * k_n, rc=rc, eta_max=eta_max,
        eta_vr_max=cage.ring_loss_factor(eta_max, alpha), g=g, k_n=k_n, h_n=h_n, k_sc=k_sc,
        k_cage=ring.k_cage, k_b_complex=driveline.complex_spring(line.k_b, line.eta_b),
        tan_phi=np.tan(phi), kappa=kappa, alpha=alpha, **own)


def natural_frequency(ring: Ring, line: Driveline) -> float:
    """The driveline's natural frequency with the ring as built [Hz]: the root of
    ``(2πf)² m_s = Re k~_eff(f)`` (eq 3, ``k~_eff`` the bearing ``k_b(1+jη_b)`` in series with
    ``k~_vr(f)``),
    found by :func:`scipy.optimize.brentq` below ``f_n,b``. ``nan`` where the ring's real
    stiffness leaves no root there (an unstable or vanishing ring)."""
    from scipy.optimize import brentq

    kappa, k_sc = ring.stack_as_seen()
    m_s = line.shaft_mass
    circuit = ring.circuit()
    k_b = complex(driveline.complex_spring(line.k_b, line.eta_b))

    def excess(f):
        if circuit is None:
            h = stack.resistive_stiffness_factor(kappa, f, ring.rc)
        else:
            h = stack.stiffness_factor(kappa, f, ring.capacitance, circuit.impedance(f))
        k_vr = complex(cage.ring_complex_stiffness(ring.k_cage, k_sc * h, ring.g))
        k_eff = complex(driveline.series_stiffness(k_b, k_vr))
        return (TWO_PI * f) ** 2 * m_s - k_eff.real

    low, high = line.f_nb * 1e-6, line.f_nb
    if not (excess(low) < 0.0 < excess(high)):
        return math.nan
    return float(brentq(excess, low, high, xtol=1e-12 * line.f_nb, rtol=1e-14))


def implied_inputs(ring: Ring, line: Driveline, reference_hz: float) -> dict:
    """The design numbers a ring implies in a driveline: κ (the stack's own), ``α = k_cage/
    Re k~_vr`` and ``β = f/f_n,b`` at ``reference_hz``, the link angle, ``k_bl``, C and the
    circuit as manual values; for display beside the parts and for the checks' inputs. A
    design with these targets does *not* rebuild the same ring in general (Table 10 sizes
    ``k_sc`` for the eq 30 resistor), which is why the ring, not these, is evaluated."""
    t = constants(ring, line, reference_hz)
    out = dict(kappa=ring.kappa, alpha=float(t.alpha), beta=float(reference_hz) / line.f_nb,
               link_angle=ring.link_angle, link_stiffness=ring.link_stiffness,
               deflection_ratio=ring.deflection_ratio, capacitance=ring.capacitance,
               shunt=ring.shunt, f_nb=line.f_nb, k_b=line.k_b, eta_b=line.eta_b,
               f_in=line.f_in)
    if ring.time_constant is not None:
        out["shunt_tuning"] = "rule"
    else:
        out["shunt_tuning"] = "manual"
        for name in CIRCUIT_PARTS[ring.shunt]:
            out[name] = getattr(ring, name)
    return out


def build(values: dict) -> tuple[Ring, Driveline, RingTuning, Circuit | None]:
    """The ring and driveline the validated design inputs ``values`` derive (Table 10 steps
    2-5, then the circuit of its rule, optimum or manual values), with the steps' constants
    (the design intent: target ``f_n``, ``k_vr,n``, …) and the circuit as chosen."""
    t = tune_ring(values["kappa"], values["alpha"], values["beta"], values["link_angle"],
                  values["f_nb"], values["k_b"], values["eta_b"], values.get("link_stiffness"),
                  values.get("frequency_tuning", "report"))
    circuit = design_circuit(values, t, (values["f_min"], values["f_max"]))
    own_kappa = float(t.kappa if t.stack_kappa is None else t.stack_kappa)
    own_k_sc = float(t.k_sc if t.stack_k_sc is None else t.stack_k_sc)
    capacitance = values.get("capacitance")
    if circuit is None:
        shunt_parts = {"time_constant": float(t.rc)}  # R_L^max = RC/C (eq 30)
    else:
        shunt_parts = {"shunt": circuit.shunt, "resistance": circuit.resistance,
                       "inductance": circuit.inductance,
                       "negative_capacitance": circuit.negative_capacitance}
    ring = Ring(kappa=own_kappa, k_sc=own_k_sc, k_cage=float(t.k_cage),
                link_angle=values["link_angle"], capacitance=capacitance,
                link_stiffness=values.get("link_stiffness"),
                deflection_ratio=values.get("deflection_ratio", 0.002), **shunt_parts)
    line = Driveline(k_b=values["k_b"], f_nb=values["f_nb"], eta_b=values["eta_b"],
                     f_in=values["f_in"])
    return ring, line, t, circuit


def design_circuit(p: dict, t: RingTuning, band: tuple[float, float]) -> Circuit | None:
    """The shunt circuit of the validated inputs ``p`` on the ring ``t``; ``None`` for the
    report's design (a resistor at R_L^max, computed from ``RC`` alone, C optional)."""
    shunt, how = p.get("shunt", "resistive"), p.get("shunt_tuning", "rule")
    if shunt == "resistive" and how == "rule":
        return None
    capacitance = p["capacitance"]
    if how == "rule":
        return rule_circuit(shunt, t, capacitance)
    if how == "optimal":
        from .tuning import optimal_circuit

        return optimal_circuit(shunt, t, capacitance, band)[0]
    k = rule_circuit(shunt, t, capacitance).modal_coupling
    return Circuit(shunt, "manual", p["resistance"],
                   p["inductance"] if shunt == "resonant" else None,
                   p["negative_capacitance"] if shunt == "negative_capacitance" else None, k)


def modal_coupling_of(t: RingTuning) -> float:
    """The driveline mode's modal coupling K of the ring as built [-] (model-notes)."""
    return float(mode_coupling(t)[2])
