"""The design: every input of the driveline damping study (Table 10 step 1) in one place."""

from __future__ import annotations

import math

import param

from ._validation import format_range


class _Checked:
    """Mixin: bound and finiteness errors that name the parameter, range and value."""

    def _validate_bounds(self, val, bounds, inclusive_bounds):
        if val is None and self.allow_None:
            return
        if bounds is None:
            bounds = (None, None)
        low, high = bounds
        ok = math.isfinite(val)
        if ok and low is not None:
            ok = val >= low if inclusive_bounds[0] else val > low
        if ok and high is not None:
            ok = val <= high if inclusive_bounds[1] else val < high
        if not ok:
            raise ValueError(f"{self.name} must be in {format_range(low, high, inclusive_bounds)}"
                             f"; got {val:g}")

    def _validate_value(self, value, allow_None):
        if allow_None and value is None:
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(
                value, "__float__"):
            low, high = self.bounds or (None, None)
            raise ValueError(f"{self.name} must be a number in "
                             f"{format_range(low, high, self.inclusive_bounds)}; got {value!r}")
        super()._validate_value(value, allow_None)


class Quantity(_Checked, param.Number):
    """A bounded real design input."""

    __slots__ = []


class Count(_Checked, param.Integer):
    """A bounded integer design input."""

    __slots__ = []

    def _validate_value(self, value, allow_None):
        import numbers

        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            low, high = self.bounds
            raise ValueError(f"{self.name} must be an integer in "
                             f"{format_range(low, high, self.inclusive_bounds)}; got {value!r}")


OPEN = (False, False)

#: Display metadata of each design input: symbol, name, SI unit, report reference.
PARAMETER_INFO = {
    "kappa": ("κ", "stack coupling factor", "-", "eqs 18-19, 31"),
    "capacitance": ("C", "stack capacitance", "F", "eq 10, Table 3"),
    "rated_voltage": ("V_rated", "stack rated voltage", "V", "Table 1 stack"),
    "alpha": ("α", "cage stiffness ratio", "-", "eq 47"),
    "link_angle": ("φ", "link angle", "deg", "eqs 32-44"),
    "deflection_ratio": ("x/a", "deflection ratio", "-", "eq 43, Fig. 25"),
    "beta": ("β", "frequency ratio", "-", "Table 10 step 3"),
    "f_nb": ("f_n,b", "baseline natural freq.", "Hz", "Table 10 step 1"),
    "k_b": ("k_b", "bearing stiffness", "N/m", "eq 1"),
    "eta_b": ("η_b", "bearing loss factor", "-", "eq 1"),
    "f_in": ("F_in", "input force", "N", "eq 4"),
    "f_min": ("f_min", "lowest frequency", "Hz", "grid"),
    "f_max": ("f_max", "highest frequency", "Hz", "grid"),
    "points": ("N", "frequency points", "-", "grid"),
}

#: The inputs of the study that define a design (the grid and optional stack data excluded).
CORE_PARAMETERS = ("kappa", "alpha", "beta", "link_angle", "f_nb", "k_b", "eta_b", "f_in")


class Design(param.Parameterized):
    """Every input of the driveline damping study (Table 10), with defaults, bounds and units.

    Bounds are open where the physics is singular. Assigning a value outside them raises
    ``ValueError`` naming the parameter, its valid range and the value. Cross-parameter rules
    (``f_min < f_max``) are checked by :meth:`validate`, which :func:`compute_spectra` calls.
    """

    kappa = Quantity(0.7, bounds=(0.0, 1.0), inclusive_bounds=OPEN, softbounds=(0.1, 0.95),
                     step=0.01, doc="Stack electromechanical coupling factor κ [-] (eqs 18-19); "
                     "0.7 piezoceramic, 0.9 single crystal.")
    alpha = Quantity(0.2, bounds=(0.0, 1.0), inclusive_bounds=(True, False),
                     softbounds=(0.0, 0.6), step=0.01,
                     doc="Cage stiffness ratio α = k_cage/k_vr [-] (eq 47); FEA gave 0.3.")
    beta = Quantity(0.8, bounds=(0.0, 1.0), inclusive_bounds=OPEN, softbounds=(0.3, 0.95),
                    step=0.01, doc="Natural frequency ratio β = f_n/f_n,b [-] (Table 10 step 3).")
    link_angle = Quantity(45.0, bounds=(0.0, 90.0), inclusive_bounds=OPEN,
                          softbounds=(10.0, 80.0), step=0.5,
                          doc="Unloaded link angle φ [deg] (eqs 32-44).")
    f_nb = Quantity(1000.0, bounds=(0.0, 1e6), inclusive_bounds=(False, True),
                    softbounds=(100.0, 5000.0), step=10.0,
                    doc="Natural frequency of the baseline driveline f_n,b [Hz].")
    k_b = Quantity(1e8, bounds=(0.0, 1e13), inclusive_bounds=(False, True),
                   softbounds=(1e6, 1e10), doc="Bearing (baseline) stiffness k_b [N/m] (eq 1).")
    eta_b = Quantity(0.01, bounds=(0.0, 1.0), inclusive_bounds=(True, True),
                     softbounds=(0.0, 0.1), step=0.001,
                     doc="Bearing loss factor η_b [-] (eq 1); 0 gives an unbounded baseline.")
    f_in = Quantity(10.0, bounds=(0.0, 1e6), inclusive_bounds=(False, True),
                    softbounds=(1.0, 100.0), step=1.0, doc="Input force amplitude F_in [N].")
    capacitance = Quantity(None, allow_None=True, bounds=(0.0, 1.0),
                           inclusive_bounds=(False, True), softbounds=(1e-9, 1e-5),
                           doc="Free stack capacitance C [F] (eq 10); optional, sets R_L^max "
                           "and the stack voltage.")
    rated_voltage = Quantity(200.0, bounds=(0.0, 1e5), inclusive_bounds=(False, True),
                             softbounds=(10.0, 1000.0), step=10.0,
                             doc="Rated stack voltage [V]; Noliac plate stacks: 200 V.")
    deflection_ratio = Quantity(0.002, bounds=(0.0, 0.1), inclusive_bounds=(False, True),
                                softbounds=(0.0001, 0.01), step=0.0001,
                                doc="Deflection ratio x/a for the eq 43 linearisation check "
                                "[-] (Fig. 25).")
    f_min = Quantity(10.0, bounds=(0.0, 1e7), inclusive_bounds=(False, True),
                     softbounds=(1.0, 1000.0), doc="Lowest grid frequency [Hz].")
    f_max = Quantity(10_000.0, bounds=(0.0, 1e7), inclusive_bounds=(False, True),
                     softbounds=(1000.0, 100_000.0), doc="Highest grid frequency [Hz].")
    points = Count(2001, bounds=(2, 100_000), inclusive_bounds=(True, True),
                   softbounds=(101, 10_001), doc="Number of log-spaced grid points, both ends "
                   "included [-].")

    def validate(self) -> dict:
        """Check the rules that involve several inputs; return :meth:`inputs`.

        Raises
        ------
        ValueError
            If ``f_min >= f_max``.
        """
        values = self.inputs()
        if not values["f_min"] < values["f_max"]:
            raise ValueError(f"f_min must be less than f_max={values['f_max']:g} Hz, in "
                             f"(0, {values['f_max']:g}); got {values['f_min']:g}")
        return values

    _inputs_cache = None

    def __setattr__(self, name, value):
        # Reading param attributes costs microseconds each, so inputs() keeps one dict; every
        # assignment (also under param.discard_events or via param.update) drops it.
        super().__setattr__(name, value)
        if name in PARAMETER_INFO:
            object.__setattr__(self, "_inputs_cache", None)

    def inputs(self) -> dict:
        """Every resolved input as a plain dict (SI units, link angle in degrees); a copy."""
        if self._inputs_cache is None:
            self._inputs_cache = {name: getattr(self, name) for name in PARAMETER_INFO}
        return dict(self._inputs_cache)

    def copy(self, **changes) -> "Design":
        """A new design with ``changes`` applied (validated)."""
        values = self.inputs()
        values.update(changes)
        return Design(**values)

    def __repr__(self) -> str:  # shorter than param's default and round-trippable
        args = ", ".join(f"{k}={v!r}" for k, v in self.inputs().items())
        return f"Design({args})"

    __str__ = __repr__
