"""Explorer state without any widgets: the design, its results, overlays and the last error.

Every change is validated first; a rejected change leaves the last good design and results
untouched and reports a message for the parameter that caused it.
"""

from __future__ import annotations

import param

from vibring_core import Design, Spectra, compute_spectra, design_checks
from vibring_core.checks import Check
from vibring_core.design import CORE_PARAMETERS

GRID = ("f_min", "f_max", "points")

#: name → (label, base design changes, overlays as (label, changes))
PRESETS = {
    "case1": ("Report case 1 (κ sweep)", dict(kappa=0.7, alpha=0.2, beta=0.8, link_angle=45.0,
                                              eta_b=0.0),
              [("κ = 0.5", dict(kappa=0.5)), ("κ = 0.7", dict(kappa=0.7)),
               ("κ = 0.9", dict(kappa=0.9))]),
    "case2": ("Report case 2 (α sweep)", dict(kappa=0.7, alpha=0.2, beta=0.8, link_angle=45.0,
                                              eta_b=0.0),
              [("α = 0.3", dict(alpha=0.3)), ("α = 0.2", dict(alpha=0.2)),
               ("α = 0.1", dict(alpha=0.1))]),
    "table1": ("Table 1 stack (κ = 0.72)", dict(kappa=0.72), []),
}


class ExplorerState(param.Parameterized):
    """The design on screen and what has been computed for it."""

    design = param.ClassSelector(class_=Design, instantiate=False)
    spectra = param.ClassSelector(class_=Spectra, allow_None=True)
    checks = param.List(default=[], item_type=Check)
    preset = param.String(default=None, allow_None=True, doc="Key of the overlaid preset.")
    reference = param.ClassSelector(class_=Design, allow_None=True, instantiate=False,
                                    doc="Pinned design drawn as a reference trace.")
    errors = param.Dict(default={}, doc="Parameter name → message of the last rejected value.")

    def __init__(self, **params):
        params.setdefault("design", Design())
        super().__init__(**params)
        self._overlay_cache: dict = {}
        self._reference_cache = None
        self._recompute()

    # -- changes -------------------------------------------------------------------------
    def apply(self, changes: dict) -> bool:
        """Apply ``changes`` one by one; keep each valid one, report each invalid one.

        Returns whether the design changed. Results are recomputed once, after all changes.
        A change that makes the design inconsistent (``f_min >= f_max``) or that the model
        cannot evaluate is rolled back.
        """
        errors = {k: v for k, v in self.errors.items() if k not in changes}
        changed = False
        for name, value in changes.items():
            old = getattr(self.design, name)
            if value == old and type(value) is type(old):
                continue
            try:
                setattr(self.design, name, value)
                self.design.validate()
            except ValueError as exc:
                with param.discard_events(self.design):
                    setattr(self.design, name, old)
                errors[name] = str(exc)
                continue
            changed = True
        if changed:
            try:
                self._recompute()
            except ValueError as exc:  # the model refused the combination: roll back all
                for name in changes:
                    errors[name] = str(exc)
                good = self.spectra.inputs  # the inputs of the last good result
                self.design.param.update(**{k: good[k] for k in changes})
                changed = False
        self.errors = errors
        return changed

    def _recompute(self) -> None:
        spectra = compute_spectra(self.design)
        checks = design_checks(self.design, spectra)
        self.spectra, self.checks = spectra, checks

    # -- presets, pinning ------------------------------------------------------------------
    def load_preset(self, key: str) -> None:
        """Set the preset's base design (grid kept) and overlay its designs; ``"reset"``
        restores every default and clears overlays and the reference."""
        self.errors = {}
        if key == "reset":  # every default, the grid included; no overlay, no reference
            self.preset, self.reference = None, None
            self.apply(Design().inputs())
            return
        _, base, _ = PRESETS[key]
        values = {k: v for k, v in {**Design().inputs(), **base}.items() if k not in GRID}
        self.preset = key
        self.apply(values)

    def overlays(self) -> dict[str, tuple[str, Spectra]]:
        """The preset's designs on the current grid, ``{"p0": (label, spectra), ...}``."""
        if self.preset is None:
            return {}
        _, base, variants = PRESETS[self.preset]
        grid = tuple(getattr(self.design, g) for g in GRID)
        key = (self.preset, grid)
        if key not in self._overlay_cache:
            self._overlay_cache.clear()
            out = {}
            for i, (label, change) in enumerate(variants):
                d = Design(**{**base, **change, **dict(zip(GRID, grid))})
                out[f"p{i}"] = (label, compute_spectra(d))
            self._overlay_cache[key] = out
        return self._overlay_cache[key]

    def pin(self) -> None:
        """Pin the current design as the reference trace."""
        self.reference = self.design.copy()
        self._reference_cache = None

    def unpin(self) -> None:
        self.reference = None
        self._reference_cache = None

    def reference_spectra(self) -> Spectra | None:
        if self.reference is None:
            return None
        grid = {g: getattr(self.design, g) for g in GRID}
        cached = self._reference_cache
        if cached is None or cached[0] != grid:
            cached = (grid, compute_spectra(self.reference.copy(**grid)))
            self._reference_cache = cached
        return cached[1]

    def query(self) -> dict:
        """The current design as URL query values (see :func:`design_query`)."""
        return design_query(self.design)


def design_query(design: Design) -> dict:
    """A design as URL query values: every core parameter, and the optional ones that differ
    from their defaults."""
    out = {name: getattr(design, name) for name in CORE_PARAMETERS}
    defaults = Design()
    for name in ("capacitance", "rated_voltage", "deflection_ratio", *GRID):
        value = getattr(design, name)
        if value is not None and value != getattr(defaults, name):
            out[name] = value
    return out


def query_text(value) -> str:
    """A query value as short text: ``45`` for 45.0, ``0.75``, ``1e-06``."""
    if isinstance(value, float) and value.is_integer() and 1 <= abs(value) < 1e15:
        return str(int(value))
    return repr(value)
