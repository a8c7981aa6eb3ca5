"""The design: every input of the driveline damping study (Table 10 step 1), declared once.

Each input is one parameter of :class:`Design`. param's own slots hold its ``label`` (the
name shown to people), ``doc`` (meaning and report reference), ``bounds`` (what the model
accepts), ``softbounds`` (the explorer's slider range) and ``step``. What param has no slot
for sits in one :class:`Spec` beside it: the symbol, the SI unit, the report reference, the
group, the display unit and factor, the link/CLI name and whether a link always carries it,
and its roles: its default tolerance, whether a spread may scatter it (and its random
stream), whether the optimiser frees it. The explorer's controls, the CLI options, the URL
keys and their types, the export ``inputs``, the tooltips, the controls table of
docs/explorer.md, the tolerance and sensitivity inputs and the optimiser's default free inputs
are all derived from here: adding a parameter to :class:`Design` (or to a subclass) is one
declaration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral

import param

from .shunt import SHUNTS, TUNINGS
from .units import ENGINEERING, UnitSystem
from .validation import check_scalar, format_range

#: Groups of inputs, in the order the explorer and the CLI help show them.
STACK = "Stack and shunt"
CAGE = "Compression cage"
DRIVELINE = "Driveline"
GRID = "Frequency grid"
SHUNT = "Shunt circuit"
LIMITS = "Ratings"


@dataclass(frozen=True)
class Spec:
    """What a design input needs beyond param's slots.

    Attributes
    ----------
    symbol : str
        Symbol used in the report and on screen (``κ``).
    unit : str
        SI unit of the value the core holds (``N/m``; ``-`` for a ratio).
    reference : str
        Where the report defines it (``eqs 18-19, 31``).
    group : str
        Control group (one of the module's group constants).
    control : {"slider", "box", "select"}
        A slider over ``softbounds`` with a typed-value box, a number box only, or a choice
        among named options (:class:`Choice`).
    key : str, optional
        Name in links and (with dashes) on the command line; default the parameter name.
    always_in_link : bool
        A link always carries it (it defines the design); else only when not the default.
    tolerance : tuple of (float, str), optional
        Its default tolerance for the sensitivity chart, ``(width, "relative")`` or
        ``(width, "absolute")`` [SI], where no spread is set for it; ``None``: not shown.
    spread_stream : int, optional
        The input is a part a tolerance spread may scatter
        (:func:`vibring_core.tolerancing.tolerance`); its random stream is
        ``(seed, spread_stream)``, fixed here so that a seed's builds stay the same whatever
        else is declared. ``None``: no spread.
    spread_part : str, optional
        What its spread scatters in the ring as built, where that is not the input itself
        (``k_cage`` for α).
    optimiser_frees : bool
        Freed by the optimiser, the front and the robust search when no free inputs are given.
    map_range : tuple of (float, float), optional
        The span [SI] a design-map axis over it covers by default; an input with one is a map
        axis although it is no slider (C: 0.1-5 µF). ``None``: a slider's axis spans its
        ``softbounds``; a number box without one is no map axis.
    """

    symbol: str
    unit: str
    reference: str
    group: str
    control: str = "slider"
    key: str | None = None
    always_in_link: bool = True
    tolerance: tuple | None = None
    spread_stream: int | None = None
    spread_part: str | None = None
    optimiser_frees: bool = False
    map_range: tuple | None = None

    def __post_init__(self):
        if self.tolerance is not None:
            width, kind = self.tolerance
            if kind not in ("relative", "absolute") or not (math.isfinite(width)
                                                             and width > 0.0):
                raise ValueError(f"tolerance must be (width > 0, 'relative' or 'absolute'); "
                                 f"got {self.tolerance!r}")
        if self.control not in ("slider", "box", "select"):
            raise ValueError(f"control must be 'slider', 'box' or 'select'; got "
                             f"{self.control!r}")
        if self.map_range is not None:
            low, high = self.map_range
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"map_range must be (low, high) with low < high; got "
                                 f"{self.map_range!r}")

    def unit_in(self, units: UnitSystem = ENGINEERING) -> str:
        """The unit its value is shown in, in ``units`` (``N/µm`` for k_b in engineering
        units, ``N/m`` in SI)."""
        return units.unit(self.unit)

    def size_in(self, units: UnitSystem = ENGINEERING) -> float:
        """SI value of one shown unit in ``units`` (``1e6`` for k_b in N/µm)."""
        return units.size(self.unit)

    @property
    def display_unit(self) -> str:
        """The unit the explorer shows by default (:data:`~vibring_core.units.ENGINEERING`)."""
        return self.unit_in(ENGINEERING)

    @property
    def display_factor(self) -> float:
        """SI value of one :attr:`display_unit` (``1e6`` for N/µm shown, N/m held)."""
        return self.size_in(ENGINEERING)


class Quantity(param.Number):
    """A bounded real design input with its :class:`Spec`."""

    # A new slot as param documents it for Parameter subclasses.
    __slots__ = ["spec"]
    _slot_defaults = {**param.Number._slot_defaults, "spec": None}

    def __init__(self, default=0.0, *, spec: Spec, **params):
        super().__init__(default, **params)
        self.spec = spec


class Count(param.Integer):
    """A bounded integer design input with its :class:`Spec`."""

    __slots__ = ["spec"]
    _slot_defaults = {**param.Integer._slot_defaults, "spec": None}

    def __init__(self, default=0, *, spec: Spec, **params):
        super().__init__(default, **params)
        self.spec = spec


class Choice(param.Selector):
    """A design input that is one of a few named options, with its :class:`Spec`."""

    __slots__ = ["spec"]
    _slot_defaults = {**param.Selector._slot_defaults, "spec": None}

    def __init__(self, default=None, *, objects, spec: Spec, **params):
        super().__init__(default=default, objects=list(objects), **params)
        self.spec = spec


def is_choice(parameter: param.Parameter) -> bool:
    """Whether a design input is a :class:`Choice` (its values are names, not numbers)."""
    return isinstance(parameter, param.Selector)


CLOSED = (True, True)


def check_value(parameter: param.Parameter, value):
    """Validate ``value`` for a design input; return it unchanged.

    Raises
    ------
    ValueError
        ``"{name} must be in {range}; got {value}"`` (or ``"must be a number"``/``"an
        integer"`` for a wrong type), for values outside the bounds or not finite.
    """
    name = parameter.name
    if is_choice(parameter):
        if isinstance(value, str) and value in parameter.objects:
            return value
        options = ", ".join(repr(o) for o in parameter.objects)
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ValueError(f"{name} must be one of {options}; got {shown}")
    low, high = parameter.bounds or (None, None)
    inclusive = parameter.inclusive_bounds
    if value is None:
        if parameter.allow_None:
            return value
        raise ValueError(f"{name} must be a number in {format_range(low, high, inclusive)}; "
                         "got None")
    if isinstance(parameter, param.Integer) and (isinstance(value, bool)
                                                 or not isinstance(value, Integral)):
        raise ValueError(f"{name} must be an integer in {format_range(low, high, inclusive)}"
                         f"; got {value!r}")
    check_scalar(name, value, low, high, inclusive)  # a finite number inside the bounds
    return value


class Design(param.Parameterized):
    """Every input of the driveline damping study (Table 10), with defaults, bounds and units.

    Bounds are the ranges the model evaluates to finite results everywhere (a property test
    samples their corners): the physics is singular at κ → 0 or 1, β → 0 or 1, a link angle
    of 0° or 90°, and a zero stiffness, frequency, force or capacitance, and the bounds stop
    short of those, far beyond any real design. Assigning a value outside them raises
    ``ValueError`` naming the parameter, its valid range and the value. Cross-parameter rules
    (``f_min < f_max``) are checked by :meth:`validate`, which :func:`compute_spectra` calls.
    """

    kappa = Quantity(
        0.7, bounds=(1e-3, 0.999), inclusive_bounds=CLOSED, softbounds=(0.05, 0.99),
        step=0.01,
        label="stack coupling factor",
        doc="Stack electromechanical coupling factor κ [-] (eqs 18-19); 0.7 piezoceramic, "
            "0.9 single crystal.",
        spec=Spec("κ", "-", "eqs 18-19, 31", STACK, tolerance=(0.02, "relative"),
                  spread_stream=0, optimiser_frees=True))
    capacitance = Quantity(
        None, allow_None=True, bounds=(1e-12, 1.0), inclusive_bounds=CLOSED,
        softbounds=(1e-9, 1e-5), step=1e-7, label="stack capacitance",
        doc="Free stack capacitance C [F] (eq 10); optional, sets R_L^max and the stack "
            "voltage.",
        spec=Spec("C", "F", "eq 10, Table 3", STACK, control="box", always_in_link=False,
                  tolerance=(0.05, "relative"), spread_stream=1, map_range=(1e-7, 5e-6)))
    rated_voltage = Quantity(
        200.0, bounds=(1e-3, 1e5), inclusive_bounds=CLOSED, softbounds=(10.0, 1000.0),
        step=10.0, label="stack rated voltage",
        doc="Rated stack voltage [V]; Noliac plate stacks: 200 V.",
        spec=Spec("V_rated", "V", "Table 1 stack", STACK, control="box",
                  always_in_link=False))
    shunt = Choice(
        "resistive", objects=SHUNTS, label="shunt circuit",
        doc="Shunt circuit on the same stack and cage [-]: resistive (the report's), resonant "
            "(series R-L) or negative_capacitance (series -C_n with R, active).",
        spec=Spec("shunt", "-", "eq 20; model-notes", SHUNT, control="select",
                  always_in_link=False))
    shunt_tuning = Choice(
        "rule", objects=TUNINGS, label="shunt tuning",
        doc="How the circuit values are chosen [-]: rule (resistive: R_L^max of eq 30; "
            "resonant: equal-peak rule on the driveline mode's modal coupling; negative "
            "capacitance: C_n = 1.2 C with the eq 30 resistor), optimal (least peak FT over "
            "the band) or manual (R, L, C_n as given).",
        spec=Spec("tuning", "-", "eq 30; model-notes", SHUNT, control="select",
                  key="shunt_tuning", always_in_link=False))
    resistance = Quantity(
        None, allow_None=True, bounds=(1e-3, 1e12), inclusive_bounds=CLOSED,
        softbounds=(1.0, 1e6), step=1.0, label="shunt resistance",
        doc="Shunt resistance R [Ω] for manual tuning.",
        spec=Spec("R", "Ω", "eq 20", SHUNT, control="box", always_in_link=False,
                  spread_stream=6))
    inductance = Quantity(
        None, allow_None=True, bounds=(1e-9, 1e6), inclusive_bounds=CLOSED,
        softbounds=(1e-3, 100.0), step=0.01, label="shunt inductance",
        doc="Series inductance L [H] of the resonant shunt, manual tuning; above ~1 H it "
            "needs a synthetic inductor.",
        spec=Spec("L", "H", "eq 20; model-notes", SHUNT, control="box",
                  always_in_link=False, spread_stream=7))
    negative_capacitance = Quantity(
        None, allow_None=True, bounds=(1e-12, 1.0), inclusive_bounds=CLOSED,
        softbounds=(1e-9, 1e-5), step=1e-7, label="negative capacitance",
        doc="Magnitude C_n [F] of the series negative capacitance, manual tuning; stable "
            "for C_n > C₀, the stack's capacitance with the shaft mass free (0.878 C at "
            "κ 0.7, α 0.2).",
        spec=Spec("C_n", "F", "model-notes", SHUNT, control="box", always_in_link=False,
                  spread_stream=8))

    alpha = Quantity(
        0.2, bounds=(0.0, 0.99), inclusive_bounds=CLOSED, softbounds=(0.0, 0.6),
        step=0.01, label="cage stiffness ratio",
        doc="Cage stiffness ratio α = k_cage/k_vr [-] (eq 47); FEA gave 0.3.",
        spec=Spec("α", "-", "eq 47", CAGE, tolerance=(0.05, "relative"), spread_stream=5,
                  spread_part="k_cage", optimiser_frees=True))
    link_angle = Quantity(
        45.0, bounds=(0.1, 89.9), inclusive_bounds=CLOSED, softbounds=(10.0, 80.0), step=0.5,
        label="link angle", doc="Unloaded link angle φ [deg] (eqs 32-44).",
        spec=Spec("φ", "deg", "eqs 32-44", CAGE, tolerance=(1.0, "absolute")))
    link_stiffness = Quantity(
        None, allow_None=True, bounds=(1e3, 1e13), inclusive_bounds=CLOSED,
        softbounds=(1e7, 1e9), step=1e6, label="link blocking stiffness",
        doc="Blocking stiffness k_bl of the links, in series with the stack [N/m]; optional, "
            "empty for rigid links (the report's model). Table 8: Con10b 49 N/µm, Con11b "
            "60 N/µm.",
        spec=Spec("k_bl", "N/m", "Sec. 3.3.2, Table 8", CAGE, control="box", key="k_bl",
                  always_in_link=False))
    deflection_ratio = Quantity(
        0.002, bounds=(1e-6, 0.1), inclusive_bounds=CLOSED, softbounds=(0.0001, 0.01),
        step=0.0001, label="deflection ratio",
        doc="Deflection ratio x/a for the eq 43 linearisation check [-] (Fig. 25).",
        spec=Spec("x/a", "-", "eq 43, Fig. 25", CAGE, always_in_link=False,
                  tolerance=(0.10, "relative")))
    beta = Quantity(
        0.8, bounds=(0.01, 0.999), inclusive_bounds=CLOSED, softbounds=(0.3, 0.95), step=0.01,
        label="frequency ratio",
        doc="Natural frequency ratio β = f_n/f_n,b [-] (Table 10 step 3).",
        spec=Spec("β", "-", "Table 10 step 3", DRIVELINE, tolerance=(0.02, "relative"),
                  optimiser_frees=True))
    frequency_tuning = Choice(
        "report", objects=("report", "complex"), label="frequency tuning",
        doc="Table 10 step 3 [-]: report (the undamped formula, the report's figures) or "
            "complex (solved with the complex ring and bearing stiffnesses: a heavily damped "
            "ring lands on β·f_n,b).",
        spec=Spec("step 3", "-", "Table 10 step 3", DRIVELINE, control="select",
                  always_in_link=False))
    f_nb = Quantity(
        1000.0, bounds=(0.1, 1e6), inclusive_bounds=CLOSED, softbounds=(100.0, 5000.0),
        step=10.0, label="baseline natural freq.",
        doc="Natural frequency of the baseline driveline f_n,b [Hz].",
        spec=Spec("f_n,b", "Hz", "Table 10 step 1", DRIVELINE, tolerance=(0.05, "relative"),
                  spread_stream=3))
    k_b = Quantity(
        1e8, bounds=(1.0, 1e13), inclusive_bounds=CLOSED, softbounds=(1e7, 1e9),
        step=1e6, label="bearing stiffness",
        doc="Bearing (baseline) stiffness k_b [N/m] (eq 1).",
        spec=Spec("k_b", "N/m", "eq 1", DRIVELINE, tolerance=(0.10, "relative"), spread_stream=2))
    eta_b = Quantity(
        0.01, bounds=(0.0, 1.0), inclusive_bounds=(True, True), softbounds=(0.0, 0.1),
        step=0.001, label="bearing loss factor",
        doc="Bearing loss factor η_b [-] (eq 1); 0 gives an unbounded baseline.",
        spec=Spec("η_b", "-", "eq 1", DRIVELINE, tolerance=(0.002, "absolute"),
                  spread_stream=4))
    f_in = Quantity(
        10.0, bounds=(1e-6, 1e6), inclusive_bounds=CLOSED, softbounds=(1.0, 100.0),
        step=1.0, label="input force", doc="Input force amplitude F_in [N].",
        spec=Spec("F_in", "N", "eq 4", DRIVELINE))
    radial_load_nominal = Quantity(
        400.0, bounds=(1e-3, 1e7), inclusive_bounds=CLOSED, softbounds=(10.0, 10_000.0),
        step=10.0, label="nominal radial load",
        doc="Nominal radial load of the ring [N]; Table 1's rig: 400 N (a static spec).",
        spec=Spec("F_r,nom", "N", "Table 1", LIMITS, control="box", always_in_link=False))
    radial_load_max = Quantity(
        845.0, bounds=(1e-3, 1e7), inclusive_bounds=CLOSED, softbounds=(10.0, 10_000.0),
        step=10.0, label="maximum radial load",
        doc="Maximum radial load of the ring [N]; Table 1's rig: 845 N.",
        spec=Spec("F_r,max", "N", "Table 1", LIMITS, control="box", always_in_link=False))
    radial_load_static = Quantity(
        0.0, bounds=(0.0, 1e7), inclusive_bounds=CLOSED, softbounds=(0.0, 10_000.0),
        step=10.0, label="static radial load",
        doc="Static radial load the ring carries besides the vibration [N] (shaft weight, "
            "gear or belt forces): within the nominal rating, and with the dynamic peak "
            "F_in·max|FT| within the maximum. Default 0: the report's dynamic load alone.",
        spec=Spec("F_r,static", "N", "Table 1", LIMITS, control="box", always_in_link=False))
    stack_preload = Quantity(
        375.0, bounds=(1e-3, 1e7), inclusive_bounds=CLOSED, softbounds=(10.0, 10_000.0),
        step=10.0, label="stack preload",
        doc="Compressive preload of the stack [N]: the dynamic stack force must stay below it "
            "or the stack sees tension. Default: 15 MPa on the 5 × 5 mm Table 1 stack, a "
            "common multilayer-stack recommendation (not from the report).",
        spec=Spec("F_pre", "N", "Sec. 3.3; Table 1 stack", LIMITS, control="box",
                  always_in_link=False))
    stack_area = Quantity(
        25e-6, bounds=(1e-9, 1.0), inclusive_bounds=CLOSED, softbounds=(1e-6, 1e-3),
        step=1e-6, label="stack face area",
        doc="Cross-section A of the stack [m²]; Table 1's NAC2013-H16: 5 × 5 mm. With the "
            "layer thickness and the material it says whether C and k_sc can be built "
            "together (the realisable_stack check).",
        spec=Spec("A", "m²", "Table 1 stack", LIMITS, control="box", always_in_link=False))
    stack_height = Quantity(
        15.8e-3, bounds=(1e-6, 10.0), inclusive_bounds=CLOSED, softbounds=(1e-3, 0.1),
        step=1e-4, label="stack height",
        doc="Active height h of the stack [m] (n = h/t layers); Table 1's NAC2013-H16: "
            "15.8 mm.",
        spec=Spec("h", "m", "Table 1 stack", LIMITS, control="box", always_in_link=False))
    layer_thickness = Quantity(
        1e-4, bounds=(1e-6, 1e-1), inclusive_bounds=CLOSED, softbounds=(2e-5, 1e-3),
        step=1e-5, label="stack layer thickness",
        doc="Thickness of one piezo layer [m]; sets the field V/t of the shunt voltage. "
            "Default 0.1 mm, stated (the report does not give it).",
        spec=Spec("t", "m", "eq 10", LIMITS, control="box", always_in_link=False))
    coercive_field = Quantity(
        1e6, bounds=(1e3, 1e9), inclusive_bounds=CLOSED, softbounds=(1e5, 1e7), step=1e5,
        label="coercive field",
        doc="Coercive field of the piezoceramic [V/m]; soft PZT ~1 kV/mm. The shunt voltage "
            "is bipolar: its field against the poling should stay below a third of it.",
        spec=Spec("E_c", "V/m", "model-notes (material facts)", LIMITS, control="box",
                  always_in_link=False))
    resistor_power_rating = Quantity(
        0.25, bounds=(1e-6, 1e6), inclusive_bounds=CLOSED, softbounds=(0.01, 100.0),
        step=0.05, label="resistor power rating",
        doc="Power rating of the shunt resistor [W] (0.25 W: a common through-hole part).",
        spec=Spec("P_R", "W", "eq 15", LIMITS, control="box", always_in_link=False))
    f_min = Quantity(
        10.0, bounds=(1e-3, 1e7), inclusive_bounds=CLOSED, softbounds=(1.0, 1000.0),
        step=1.0, label="lowest frequency", doc="Lowest grid frequency [Hz].",
        spec=Spec("f_min", "Hz", "grid", GRID, control="box", always_in_link=False))
    f_max = Quantity(
        10_000.0, bounds=(1e-3, 1e7), inclusive_bounds=CLOSED,
        softbounds=(1000.0, 100_000.0), step=100.0, label="highest frequency",
        doc="Highest grid frequency [Hz].",
        spec=Spec("f_max", "Hz", "grid", GRID, control="box", always_in_link=False))
    points = Count(
        2001, bounds=(2, 100_000), inclusive_bounds=(True, True), softbounds=(101, 10_001),
        step=100, label="frequency points",
        doc="Number of log-spaced grid points, both ends included [-].",
        spec=Spec("N", "-", "grid", GRID, control="box", always_in_link=False))
    @classmethod
    def input_parameters(cls) -> dict[str, param.Parameter]:
        """The design inputs (every parameter with a :class:`Spec`), in declaration order."""
        cached = cls.__dict__.get("_input_parameters")
        if cached is None:
            cached = {name: p for name, p in cls.param.objects("existing").items()
                      if isinstance(getattr(p, "spec", None), Spec)}
            type.__setattr__(cls, "_input_parameters", cached)
        return cached

    @classmethod
    def groups(cls) -> dict[str, list[str]]:
        """Group name → its inputs, groups in the order of their first input."""
        out: dict[str, list[str]] = {}
        for name, p in cls.input_parameters().items():
            out.setdefault(p.spec.group, []).append(name)
        return out

    @classmethod
    def spread_inputs(cls) -> tuple[str, ...]:
        """The parts a tolerance spread may scatter (``Spec.spread_stream`` set), in the order
        of their random streams."""
        specs = {n: p.spec for n, p in cls.input_parameters().items()
                 if p.spec.spread_stream is not None}
        return tuple(sorted(specs, key=lambda n: specs[n].spread_stream))

    @classmethod
    def default_tolerances(cls) -> dict[str, tuple]:
        """Input → its default tolerance ``(width, "relative" | "absolute")`` for the
        sensitivity chart (``Spec.tolerance``), in declaration order."""
        return {n: p.spec.tolerance for n, p in cls.input_parameters().items()
                if p.spec.tolerance is not None}

    @classmethod
    def optimiser_free(cls) -> tuple[str, ...]:
        """The inputs the optimiser, the front and the robust search free by default
        (``Spec.optimiser_frees``), in declaration order."""
        return tuple(n for n, p in cls.input_parameters().items() if p.spec.optimiser_frees)

    @classmethod
    def grid_parameters(cls) -> tuple[str, ...]:
        """The inputs of the frequency grid (kept by presets, shared by overlays)."""
        return tuple(cls.groups().get(GRID, ()))

    def validate(self, changed: str | None = None) -> dict:
        """Check the rules that involve several inputs; return :meth:`inputs`.

        Parameters
        ----------
        changed : str, optional
            The input just changed: the message names it (``f_max`` when ``f_max`` moved
            below ``f_min``), else ``f_min``.

        Raises
        ------
        ValueError
            If ``f_min >= f_max``.
        """
        values = self.inputs()
        self._validate_shunt(values, changed)
        nominal, most = values["radial_load_nominal"], values["radial_load_max"]
        if not most >= nominal:
            if changed == "radial_load_nominal":
                raise ValueError(f"radial_load_nominal must be at most radial_load_max="
                                 f"{most:g} N; got {nominal:g}")
            raise ValueError(f"radial_load_max must be at least radial_load_nominal="
                             f"{nominal:g} N; got {most:g}")
        f_min, f_max = values["f_min"], values["f_max"]
        if not f_min < f_max:
            if changed == "f_max":
                high = type(self).param["f_max"].bounds[1]
                raise ValueError(f"f_max must be greater than f_min={f_min:g} Hz, in "
                                 f"({f_min:g}, {high:g}]; got {f_max:g}")
            low = type(self).param["f_min"].bounds[0]
            raise ValueError(f"f_min must be less than f_max={f_max:g} Hz, in "
                             f"[{low:g}, {f_max:g}); got {f_min:g}")
        return values

    #: What each circuit needs beyond the stack capacitance, when tuned by hand.
    MANUAL_VALUES = {"resistive": ("resistance",), "resonant": ("resistance", "inductance"),
                     "negative_capacitance": ("resistance", "negative_capacitance")}

    @staticmethod
    def circuit_values_used(shunt: str, tuning: str) -> tuple[str, ...]:
        """The circuit values (of :data:`MANUAL_VALUES`) a circuit and tuning use: its R, L or
        C_n when tuned by hand, none otherwise (the rule or the optimum chooses them)."""
        return Design.MANUAL_VALUES.get(shunt, ()) if tuning == "manual" else ()

    #: Every circuit value an input may hold.
    CIRCUIT_VALUES = ("resistance", "inductance", "negative_capacitance")

    @staticmethod
    def unused_circuit_values(values: dict) -> tuple[str, ...]:
        """The circuit values given in ``values`` that its circuit and tuning do not use."""
        used = Design.circuit_values_used(values.get("shunt", "resistive"),
                                          values.get("shunt_tuning", "rule"))
        return tuple(n for n in Design.CIRCUIT_VALUES
                     if values.get(n) is not None and n not in used)

    @staticmethod
    def _validate_shunt(values: dict, changed: str | None) -> None:
        shunt, tuning = values.get("shunt", "resistive"), values.get("shunt_tuning", "rule")
        # A value the design does not use is not part of it (a link, export or report would
        # carry a part nobody builds).
        for name in Design.unused_circuit_values(values):
            users = [k.replace("_", "-") for k, v in Design.MANUAL_VALUES.items() if name in v]
            which = users[0] if len(users) == 1 else ", ".join(users[:-1]) + " or " + users[-1]
            raise ValueError(
                f"{name} applies to manual tuning of the {which} shunt; this "
                f"design's {shunt.replace('_', '-')} shunt with {tuning} tuning does not use "
                f"it (leave it empty, or choose manual tuning)")
        if shunt == "resistive" and tuning == "rule":
            return  # the report's design: C is optional
        if values.get("capacitance") is None:
            low, high = Design.param["capacitance"].bounds
            what = (f"the {shunt.replace('_', '-')} shunt" if shunt != "resistive"
                    else f"{tuning} tuning")
            raise ValueError(f"capacitance is needed by {what}: give the stack capacitance "
                             f"C in [{low:g}, {high:g}] F; got None")
        if tuning == "manual":
            for name in Design.MANUAL_VALUES[shunt]:
                if values.get(name) is None:
                    low, high = Design.param[name].bounds
                    unit = Design.param[name].spec.unit
                    raise ValueError(f"{name} is needed by manual tuning of the "
                                     f"{shunt.replace('_', '-')} shunt: give it in "
                                     f"[{low:g}, {high:g}] {unit}; got None")
            cn, c = values.get("negative_capacitance"), values["capacitance"]
            if shunt == "negative_capacitance":
                limit = float(negative_capacitance_limit_of(values))
                if not cn > limit * c:
                    high = Design.param["negative_capacitance"].bounds[1]
                    low = limit * c
                    raise ValueError(
                        f"negative_capacitance must be greater than C₀ = {limit:.4g}·C = "
                        f"{low:.4g} F, in ({low:.4g}, {high:g}] F: c = C_n/C = {cn / c:.4g} "
                        f"is past the stability limit C₀/C = {limit:.4g} of the series "
                        f"negative capacitance on this ring (C₀: the stack's capacitance "
                        f"with the shaft mass free); got {cn:g}")

    _inputs_cache = None

    def __setattr__(self, name, value):
        # Every assignment of an input (constructor keywords, param.update, plain setattr) is
        # checked here first, so errors name the parameter, its range and the value.
        inputs = type(self).input_parameters()
        if name in inputs:
            check_value(inputs[name], value)
        super().__setattr__(name, value)
        if name in inputs:
            # Reading param attributes costs microseconds each, so inputs() keeps one dict.
            object.__setattr__(self, "_inputs_cache", None)

    def inputs(self) -> dict:
        """Every resolved input as a plain dict (SI units, link angle in degrees); a copy."""
        if self._inputs_cache is None:
            self._inputs_cache = {name: getattr(self, name)
                                  for name in type(self).input_parameters()}
        return dict(self._inputs_cache)

    def build(self):
        """The ring and driveline this design derives (Table 10 steps 2-5, then its circuit):
        ``(Ring, Driveline)`` of :mod:`vibring_core.ring`, the hardware to make. Validated
        first (``ValueError`` as :meth:`validate`)."""
        from .ring import build

        ring, line, _, _ = build(self.validate())
        return ring, line

    def copy(self, **changes) -> "Design":
        """A new design of the same class with ``changes`` applied (validated)."""
        values = self.inputs()
        values.update(changes)
        return type(self)(**values)

    def __repr__(self) -> str:  # shorter than param's default and round-trippable
        args = ", ".join(f"{k}={v!r}" for k, v in self.inputs().items())
        return f"{type(self).__name__}({args})"

    __str__ = __repr__


def negative_capacitance_limit_of(values: dict):
    """``C₀/C`` (:func:`~vibring_core.shunt.negative_capacitance_limit`) of the ring Table 10
    builds for the inputs ``values``, through compliant links where given [-]; the inputs may
    be arrays of one shape (many designs), and so is the result then."""
    from .shunt import negative_capacitance_limit
    from .sizing import tune_ring

    t = tune_ring(values["kappa"], values["alpha"], values["beta"], values["link_angle"],
                  values["f_nb"], values["k_b"], values["eta_b"], values.get("link_stiffness"),
                  values.get("frequency_tuning", "report"))
    return negative_capacitance_limit(t.kappa, t.k_sc, t.k_cage, t.g)
