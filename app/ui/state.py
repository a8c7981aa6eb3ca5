"""Explorer state without any widgets: the design, its results, overlays and the last errors.

Every change is validated first; a rejected change leaves the last good design and results
untouched and reports a message for the parameter that caused it. Whatever the model raises,
the state rolls back to its last good design, so a session is never left half-changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import param

from vibring_core import (Design, Driveline, Ring, Spectra, compute_spectra, design_checks,
                          ring_spectra, stack)
from vibring_core.checks import Check, spectra_checks
from vibring_core.ring import DESIGN_INPUTS_REPLACED, DRIVELINE_INPUTS
from vibring_core.circuit import rule_circuit
from vibring_core.shunt import SHUNTS
from vibring_core.units import UNIT_SYSTEMS, UnitSystem

from vibring_core.links import design_query, ring_query
from app.ui.named import MAX_NAMED, clean_name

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


#: The ring's parts that have a design control of the same meaning: with a ring as built,
#: moving that control moves the ring (a calibrated prototype's κ, C, link angle, k_bl).
RING_EDITABLE = ("kappa", "capacitance", "link_angle", "link_stiffness", "deflection_ratio")


def _same_part(value, part) -> bool:
    """A control's value is the ring's part as shown (its display rounding, ~12 digits, is
    not a move: a control echoing the part it was given leaves the ring as it is)."""
    if value is None or part is None or isinstance(value, str):
        return value == part
    try:
        return math.isclose(float(value), float(part), rel_tol=1e-9, abs_tol=0.0)
    except (TypeError, ValueError, OverflowError):
        return False


class _Shown:
    def __init__(self, values: dict):
        self._values = values

    def inputs(self) -> dict:
        return dict(self._values)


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


#: Frequency points the explorer draws at most: every slider step sends each plot's columns,
#: ~34 bytes a point (10 001 points: ~0.3 MB a step; the model's 100 000 would be 2.8 MB a
#: step and 13.6 MB at load). The command line and the core take up to the model's limit.
MAX_POINTS = 10_001


class ExplorerState(param.Parameterized):
    """The design on screen and what has been computed for it."""

    design = param.ClassSelector(class_=Design, instantiate=False)
    spectra = param.ClassSelector(class_=Spectra, allow_None=True)
    checks = param.List(default=[], item_type=Check)
    preset = param.String(default=None, allow_None=True, doc="Key of the overlaid preset.")
    reference = param.ClassSelector(class_=Design, allow_None=True, instantiate=False,
                                    doc="Pinned design drawn as a reference trace.")
    errors = param.Dict(default={}, doc="Parameter name → message of the last rejected value.")
    compare_shunts = param.Boolean(default=False, doc="Overlay the three shunt circuits on "
                                                      "the current hardware.")
    units = param.Selector(default="engineering", objects=list(UNIT_SYSTEMS), doc=(
        "The unit system the page shows (vibring_core.units): engineering (N/µm, µF, mW, %) "
        "or SI. A view setting, not part of the design: a link carries it as units=SI."))
    ring = param.ClassSelector(class_=Ring, allow_None=True, doc=(
        "A ring as built given by its parts, evaluated in the design's driveline with its "
        "ratings and grid instead of the ring the design derives (None: the design's)."))

    def __init__(self, **params):
        params.setdefault("design", Design())
        super().__init__(**params)
        self._overlay_cache: dict = {}
        self._reference_cache = None
        #: Named designs, in the order they were saved (name → design).
        self.named: dict[str, Design] = {}
        self._named_cache: dict = {}
        self._recompute()

    @property
    def unit_system(self) -> UnitSystem:
        """The :class:`~vibring_core.units.UnitSystem` of :attr:`units`."""
        return UNIT_SYSTEMS[self.units]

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
        refused: dict[str, str] = {}
        ring_changed: list[str] = []
        if self.ring is not None:  # the ring's parts replace these inputs
            edits = {n: v for n, v in changes.items()
                     if n in RING_EDITABLE and not _same_part(v, getattr(self.ring, n))}
            if edits:  # a part the sliders share with the ring: the ring moves
                try:
                    self.set_ring(replace(self.ring, **edits))
                    ring_changed = list(edits)
                except (ValueError, TypeError) as exc:
                    refused.update({n: str(exc) for n in edits})
            for name in [n for n in changes if n in DESIGN_INPUTS_REPLACED
                         and n not in RING_EDITABLE]:
                if changes[name] != getattr(design, name):
                    refused[name] = (f"{name} is given by the ring as built: edit its parts "
                                     "in the Ring as built card, or go back to the design")
            changes = {n: v for n, v in changes.items() if n not in DESIGN_INPUTS_REPLACED}
        drops = self._drop_circuit_values(changes)
        if drops is None:
            pending = self._apply_together(changes, changed)
        else:  # a circuit switch as one edit, with the values it uses; then any it does not
            used = Design.circuit_values_used(changes.get("shunt", design.shunt),
                                              changes.get("shunt_tuning", design.shunt_tuning))
            together = {n: v for n, v in changes.items()
                        if n not in Design.CIRCUIT_VALUES or n in used}
            unused = {n: v for n, v in changes.items() if n not in together}
            first = {**drops, **self._manual_start({**drops, **changes}), **together}
            pending = {**self._apply_together(first, changed), **unused}
        # Several passes: a value that needs another of the same call (manual tuning needs its
        # R, which a link may list after it) is taken once that one is in.
        while pending:
            errors = {}
            for name, value in pending.items():
                old = getattr(design, name)
                if value == old and type(value) is type(old):
                    continue
                if (name == "points" and isinstance(value, (int, float))
                        and MAX_POINTS < value <= type(design).param["points"].bounds[1]):
                    errors[name] = (f"points must be in [2, {MAX_POINTS}] in the explorer (the "
                                    f"command line computes up to "
                                    f"{type(design).param['points'].bounds[1]}); got {value}")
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
            if len(errors) == len(pending) or not errors:
                break
            pending = {name: pending[name] for name in errors}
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
        errors = {**refused, **errors}
        if changed or errors:
            self.errors = errors
        if ring_changed and not changed and not errors:
            self.errors = {}
        if self.compare_shunts and design.capacitance is None:
            self.compare_shunts = False  # nothing to compare without C
        return Outcome(tuple(ring_changed + changed), errors)

    def _apply_together(self, changes: dict, changed: list) -> dict:
        """Try ``changes`` as one edit (a circuit switch, its dropped and its new values hang
        together: manual tuning needs its R, and R is only valid with manual tuning); return
        what is left to apply one by one (everything, when they do not hold together)."""
        design = self.design
        moving = {n: v for n, v in changes.items()
                  if not (v == getattr(design, n) and type(v) is type(getattr(design, n)))}
        if len(moving) < 2 or "points" in moving:
            return dict(moving)
        old = {n: getattr(design, n) for n in moving}
        try:
            with param.discard_events(design):
                for name, value in moving.items():
                    setattr(design, name, value)
            design.validate()
        except ValueError:
            with param.discard_events(design):
                for name, value in old.items():
                    setattr(design, name, value)
            return dict(changes)
        with param.discard_events(design):  # set again with events, for the watchers
            for name, value in old.items():
                setattr(design, name, value)
        design.param.update(**moving)
        changed.extend(moving)
        return {}

    def _drop_circuit_values(self, changes: dict) -> dict:
        """Switching the circuit or its tuning drops every circuit value (``None``; ``None``
        when nothing switches), the values given with the switch being applied after it: a
        value belongs to the circuit that uses it, so no link, export or
        report carries a part nobody builds, and manual tuning starts from the new circuit's
        tuned values (:meth:`_manual_start`), not from another circuit's stale ones."""
        d = self.design
        switched = any(n in changes and changes[n] != getattr(d, n)
                       for n in ("shunt", "shunt_tuning"))
        if not switched:
            return None
        return {n: None for n in Design.CIRCUIT_VALUES if getattr(d, n) is not None}

    def _manual_start(self, changes: dict) -> dict:
        """Circuit values to start manual tuning from: switching to ``manual`` (or to another
        circuit while manual) fills the empty R, L, C_n with the values the circuit was tuned
        to (or its rule's), so a user tweaks the optimum rather than starting from nothing."""
        d = self.design
        shunt = changes.get("shunt", d.shunt)
        capacitance = changes.get("capacitance", d.capacitance)
        if changes.get("shunt_tuning", d.shunt_tuning) != "manual" or capacitance is None:
            return {}
        needed = [n for n in Design.MANUAL_VALUES.get(shunt, ())
                  if changes.get(n, getattr(d, n)) is None]
        if not needed:
            return {}
        circuit = self.spectra.circuit if self.spectra is not None else None
        if circuit is None or circuit.shunt != shunt:
            circuit = rule_circuit(shunt, self.spectra.tuning, capacitance)
        values = dict(resistance=circuit.resistance, inductance=circuit.inductance,
                      negative_capacitance=circuit.negative_capacitance)
        return {n: float(f"{values[n]:.6g}") for n in needed if values[n] is not None}

    def _recompute(self) -> None:
        if self.ring is not None:
            spectra = self.ring_result(self.ring)
            checks = spectra_checks(spectra)
        else:
            spectra = compute_spectra(self.design)
            checks = design_checks(self.design, spectra)
        self.spectra, self.checks = spectra, checks

    def shown_design(self):
        """What the controls show (anything with ``inputs()``): the design, or with a ring
        as built the design's values and the ring's parts in the controls they share
        (:data:`RING_EDITABLE`; not a design: the two need not make a valid one)."""
        if self.ring is None:
            return self.design
        values = {**self.design.inputs(), **{n: getattr(self.ring, n) for n in RING_EDITABLE}}
        return _Shown(values)

    def ring_result(self, ring: Ring) -> Spectra:
        """``ring`` in the design's driveline, judged with its ratings on its grid."""
        values = self.design.inputs()
        line = Driveline(**{n: values[n] for n in DRIVELINE_INPUTS})
        settings = {n: v for n, v in values.items()
                    if n not in DESIGN_INPUTS_REPLACED and n not in DRIVELINE_INPUTS}
        return ring_spectra(ring, line, settings=settings)

    def set_ring(self, ring: Ring | None) -> None:
        """Evaluate ``ring`` (given by its parts) instead of the design's own, or (``None``)
        go back to the design. A ring the model refuses raises ``ValueError`` and changes
        nothing."""
        old = self.ring
        self.ring = ring
        try:
            self._recompute()
        except ValueError:
            self.ring = old
            self._recompute()
            raise
        if ring is not None:
            self.compare_shunts = False  # compares a design's circuits, not this ring's

    # -- presets, pinning ------------------------------------------------------------------
    def load_preset(self, key: str) -> Outcome:
        """Set the preset's base design (grid kept) and overlay its designs; ``"reset"``
        restores every default and clears overlays and the reference."""
        self.compare_shunts = False  # a preset's overlays take the slots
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

    def compare(self, on: bool) -> None:
        """Overlay the three shunt circuits on the current hardware (it follows every move), or
        stop. Needs the stack capacitance; the preset's overlays give way.

        Raises
        ------
        ValueError
            Without a capacitance.
        """
        if on and self.design.capacitance is None:
            low, high = Design.param["capacitance"].bounds
            raise ValueError(f"capacitance is needed to compare shunts: give the stack "
                             f"capacitance C in [{low:g}, {high:g}] F; got None")
        self.compare_shunts = on
        if on:
            self.preset = None

    def shunt_comparison(self) -> dict[str, tuple[Spectra, list[Check]]]:
        """The three circuits on the current hardware, each tuned as the current one is (by
        rule, or optimally; a hand-tuned design compares the optimal circuits): label →
        (spectra, checks). Cached on the design."""
        d = self.design
        tuning = "optimal" if d.shunt_tuning == "manual" else d.shunt_tuning
        key = ("compare", tuple(d.inputs().items()))
        if key not in self._overlay_cache:
            self._overlay_cache.clear()
            out = {}
            for kind in SHUNTS:
                other = d.copy(shunt=kind, shunt_tuning=tuning,
                               **dict.fromkeys(Design.CIRCUIT_VALUES))
                try:
                    spectra = compute_spectra(other)
                except ValueError:  # e.g. a circuit that leaves the mode undamped: left out
                    continue
                out[f"{kind.replace('_', ' ')} · {tuning}"] = (spectra,
                                                               design_checks(other, spectra))
            self._overlay_cache[key] = out
        return self._overlay_cache[key]

    def overlays(self) -> dict[str, tuple[str, Spectra]]:
        """The preset's designs on the current grid, ``{"p0": (label, spectra), ...}``, or the
        three shunt circuits when comparing them."""
        if self.compare_shunts:
            return {f"p{i}": (label, spectra) for i, (label, (spectra, _)) in
                    enumerate(self.shunt_comparison().items())}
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
            A bad name, or :data:`~app.ui.named.MAX_NAMED` designs already kept.
        """
        name = clean_name(name)
        if name not in self.named and len(self.named) >= MAX_NAMED:
            raise ValueError(f"at most {MAX_NAMED} named designs; remove one first")
        # A ring evaluated by its parts is kept as that ring (evaluated again in the
        # driveline of the moment), a design as its inputs.
        self.named[name] = self.ring if self.ring is not None else self.design.copy()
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
            if isinstance(design, Ring):  # in this design's driveline, ratings and grid
                key = (design, tuple(self.design.inputs().items()))
            else:
                key = (tuple(design.inputs().items()), tuple(grid.values()))
            cached = self._named_cache.get(name)
            if cached is None or cached[0] != key:
                if isinstance(design, Ring):
                    spectra = self.ring_result(design)
                    cached = (key, spectra, spectra_checks(spectra))
                else:
                    on_grid = design.copy(**grid)
                    spectra = compute_spectra(on_grid)
                    cached = (key, spectra, design_checks(on_grid, spectra))
                self._named_cache[name] = cached
            results[name] = cached[1:]
        for name in [n for n in self._named_cache if n not in self.named]:
            del self._named_cache[name]
        return results

    def query(self) -> dict:
        """The current design as link values (see :func:`vibring_core.links.design_query`); with a
        ring as built, its parts (``ring_*``) instead of the inputs they replace."""
        if self.ring is None:
            return design_query(self.design)
        keys = {Design.param[n].spec.key or n for n in DESIGN_INPUTS_REPLACED}
        out = {k: v for k, v in design_query(self.design).items() if k not in keys}
        return {**out, **ring_query(self.ring)}
