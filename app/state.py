"""Explorer state without any widgets: the design, its results, overlays and the last errors.

Every change is validated first; a rejected change leaves the last good design and results
untouched and reports a message for the parameter that caused it. Whatever the model raises,
the state rolls back to its last good design, so a session is never left half-changed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import param

from vibring_core import Design, Spectra, compute_spectra, design_checks, stack
from vibring_core.checks import Check

from app.links import design_query
from app.named import MAX_NAMED, clean_name

#: name → (label, base design changes, overlays as (label, changes))
TABLE1 = stack.TABLE1_STACK
#: The Table 1 stack's capacitance from its stated layer thickness (0.65 µF).
TABLE1_C = float(stack.stack_capacitance(TABLE1["height"], TABLE1["layer_thickness"],
                                         TABLE1["area"], TABLE1["relative_permittivity"]))
PRESETS = {
    "case1": ("Report case 1 (κ sweep)", dict(kappa=0.7, alpha=0.2, beta=0.8, link_angle=45.0,
                                              eta_b=0.0),
              [("κ = 0.5", dict(kappa=0.5)), ("κ = 0.7", dict(kappa=0.7)),
               ("κ = 0.9", dict(kappa=0.9))]),
    "case2": ("Report case 2 (α sweep)", dict(kappa=0.7, alpha=0.2, beta=0.8, link_angle=45.0,
                                              eta_b=0.0),
              [("α = 0.3", dict(alpha=0.3)), ("α = 0.2", dict(alpha=0.2)),
               ("α = 0.1", dict(alpha=0.1))]),
    "table1": ("Table 1 stack (κ = 0.72)", dict(kappa=TABLE1["kappa"], capacitance=TABLE1_C),
               []),
    "table8": ("Table 8 links (Con10b, Con11b)", dict(kappa=TABLE1["kappa"]),
               [("rigid links", dict(link_stiffness=None)),
                ("Con10b 49 N/µm", dict(link_stiffness=49e6)),
                ("Con11b 60 N/µm", dict(link_stiffness=60e6))]),
}


@dataclass(frozen=True)
class Outcome:
    """What :meth:`ExplorerState.apply` did: the inputs it ``changed`` and those it
    ``rejected`` (name → message; the design keeps its last good value there)."""

    changed: tuple[str, ...] = ()
    rejected: dict = field(default_factory=dict)

    @property
    def touched(self) -> tuple[str, ...]:
        """Every input whose widget must show the state's value now."""
        return (*self.changed, *self.rejected)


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
        #: Named designs, in the order they were saved (name → design).
        self.named: dict[str, Design] = {}
        self._named_cache: dict = {}
        self._recompute()

    # -- changes -------------------------------------------------------------------------
    def apply(self, changes: dict) -> Outcome:
        """Apply ``changes`` one by one; keep each valid one, report each invalid one.

        Results are recomputed once, after all changes. A change that makes the design
        inconsistent (``f_min >= f_max``) or that the model cannot evaluate is rolled back.
        The errors shown are those of this call when it changed or rejected anything (an
        earlier message does not outlive the next accepted edit); a call that did nothing
        (a widget echoing the state's own value) leaves them as they were.
        """
        design = self.design
        errors: dict[str, str] = {}
        changed: list[str] = []
        for name, value in changes.items():
            old = getattr(design, name)
            if value == old and type(value) is type(old):
                continue
            try:
                setattr(design, name, value)
                design.validate(changed=name)
            except ValueError as exc:
                with param.discard_events(design):
                    setattr(design, name, old)
                errors[name] = str(exc)
                continue
            changed.append(name)
        if changed:
            try:
                self._recompute()
            except Exception as exc:  # the model refused the combination: roll back all
                message = (str(exc) if isinstance(exc, ValueError) else
                           f"the model cannot evaluate this design ({type(exc).__name__})")
                for name in changed:
                    errors[name] = message
                good = self.spectra.inputs  # the inputs of the last good result
                design.param.update(**{k: good[k] for k in changed})
                changed = []
        if changed or errors:
            self.errors = errors
        return Outcome(tuple(changed), errors)

    def _recompute(self) -> None:
        spectra = compute_spectra(self.design)
        checks = design_checks(self.design, spectra)
        self.spectra, self.checks = spectra, checks

    # -- presets, pinning ------------------------------------------------------------------
    def load_preset(self, key: str) -> Outcome:
        """Set the preset's base design (grid kept) and overlay its designs; ``"reset"``
        restores every default and clears overlays and the reference."""
        if key == "reset":  # every default, the grid included; no overlay, no reference
            self.preset, self.reference = None, None
            outcome = self.apply(type(self.design)().inputs())
        else:
            _, base, _ = PRESETS[key]
            grid = type(self.design).grid_parameters()
            values = {k: v for k, v in {**type(self.design)().inputs(), **base}.items()
                      if k not in grid}
            self.preset = key
            outcome = self.apply(values)
        self.errors = dict(outcome.rejected)
        return outcome

    def overlays(self) -> dict[str, tuple[str, Spectra]]:
        """The preset's designs on the current grid, ``{"p0": (label, spectra), ...}``."""
        if self.preset is None:
            return {}
        _, base, variants = PRESETS[self.preset]
        grid = {g: getattr(self.design, g) for g in type(self.design).grid_parameters()}
        key = (self.preset, tuple(grid.values()))
        if key not in self._overlay_cache:
            self._overlay_cache.clear()
            out = {}
            for i, (label, change) in enumerate(variants):
                d = type(self.design)(**{**base, **change, **grid})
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
        grid = {g: getattr(self.design, g) for g in type(self.design).grid_parameters()}
        cached = self._reference_cache
        if cached is None or cached[0] != grid:
            cached = (grid, compute_spectra(self.reference.copy(**grid)))
            self._reference_cache = cached
        return cached[1]

    # -- named designs ---------------------------------------------------------------------
    def save_named(self, name: str) -> str:
        """Keep the current design under ``name`` (the same name is replaced); returns the
        cleaned name.

        Raises
        ------
        ValueError
            A bad name, or :data:`~app.named.MAX_NAMED` designs already kept.
        """
        name = clean_name(name)
        if name not in self.named and len(self.named) >= MAX_NAMED:
            raise ValueError(f"at most {MAX_NAMED} named designs; remove one first")
        self.named[name] = self.design.copy()
        return name

    def add_named(self, designs: dict[str, Design]) -> list[str]:
        """Add designs read from a file; returns what could not be added."""
        problems = []
        for name, design in designs.items():
            if name not in self.named and len(self.named) >= MAX_NAMED:
                problems.append(f"{name!r} skipped: at most {MAX_NAMED} named designs")
                continue
            self.named[name] = design
        return problems

    def remove_named(self, name: str) -> None:
        self.named.pop(name, None)

    def load_named(self, name: str) -> Outcome:
        """Make the named design the current one (the grid kept)."""
        grid = type(self.design).grid_parameters()
        return self.apply({k: v for k, v in self.named[name].inputs().items() if k not in grid})

    def named_results(self) -> dict[str, tuple[Spectra, list[Check]]]:
        """Each named design's spectra and checks on the current grid, computed again only
        when the design or the grid changed."""
        grid = {g: getattr(self.design, g) for g in type(self.design).grid_parameters()}
        results = {}
        for name, design in self.named.items():
            key = (tuple(design.inputs().items()), tuple(grid.values()))
            cached = self._named_cache.get(name)
            if cached is None or cached[0] != key:
                on_grid = design.copy(**grid)
                spectra = compute_spectra(on_grid)
                cached = (key, spectra, design_checks(on_grid, spectra))
                self._named_cache[name] = cached
            results[name] = cached[1:]
        for name in [n for n in self._named_cache if n not in self.named]:
            del self._named_cache[name]
        return results

    def query(self) -> dict:
        """The current design as link values (see :func:`app.links.design_query`)."""
        return design_query(self.design)
