""""Find the best design": the free inputs, an objective and an optional peak-FT limit, run
on a worker thread (:func:`vibring_core.optimise`, every check passing); the result is loaded,
kept as the named design "optimum" (a trace, a table row, a marker on the map) and what bound
it is said.
"""

from __future__ import annotations

import html

import panel as pn

from vibring_core import Design, optimise
from vibring_core.checks import TITLES as CHECK_TITLES
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui.cards import lazy_card
from app.ui.jobs import Job
from vibring_core.links import parse_peak_ft
from app.ui.map_settings import AXES, axis_label
from app.ui.widgets import HTML, message_line, say

#: Objective label → (metric, needs the peak-FT limit as a constraint).
OBJECTIVES = {"least peak FT": ("peak_ft_db", False),
              "largest FT reduction": ("ft_reduction_db", False),
              "most power at a peak-FT limit": ("peak_power_mean_w", True)}
DEFAULT_FREE = Design.optimiser_free()  # (Spec.optimiser_frees)
NAME = "optimum"
ROBUST_NAME = "robust optimum"


def _inputs_text(values: dict, units: UnitSystem, sep: str = " = ") -> str:
    """``κ = 0.72, k_b = 100 N/µm``: inputs (SI) in ``units``."""
    return ", ".join(f"{Design.param[n].spec.symbol}{sep}"
                     f"{units.text(v, Design.param[n].spec.unit)}" for n, v in values.items())


def _objective(name: str, units: UnitSystem) -> tuple[str, str, float]:
    """An objective's label, shown unit and the SI value of one, in ``units``."""
    from app.ui.map_settings import METRICS, metric_unit

    return (METRICS.get(name, (name,))[0], *metric_unit(name, units))


def describe(result, units: UnitSystem = ENGINEERING) -> str:
    """What was found and what stops it, as one paragraph of text, in ``units``."""
    label, unit, size = _objective(result.objective, units)
    free = result.record.get("free", ())
    values = _inputs_text({n: getattr(result.design, n) for n in free}, units)
    text = (f"{'Optimum' if result.feasible else 'No design passes every check; closest'}: "
            f"{label} {result.value / size:.4g} {unit} at {values} "
            f"({result.evaluations} designs evaluated).")
    bounds = [f"{Design.param[n].spec.symbol} at its {side} bound" for n, side
              in result.at_bounds.items()]
    binding = [CHECK_TITLES.get(c, c) for c in result.binding]
    if bounds or binding:
        text += " Bound by: " + "; ".join(bounds + binding) + "."
    else:
        text += " Nothing binds: an interior optimum."
    return text


def robust_html(both: dict, units: UnitSystem = ENGINEERING) -> str:
    """The nominal and the robust optimum side by side: inputs, nominal value, yield (no
    warning) and the 5-95 % of the objective over the same builds, in ``units``."""
    label, unit, size = _objective(both["objective"], units)
    rows = []
    for name, row in (("nominal optimum", both["nominal"]),
                      ("robust optimum", both["robust_optimum"])):
        inputs = _inputs_text(row["inputs"], units, " ")
        lo, _, hi = row["percentiles"]
        rows.append(f"<tr><td>{name}</td><td>{html.escape(inputs)}</td>"
                    f"<td>{row['value'] / size:.4g}</td>"
                    f"<td>{units.fraction(row['yield_sound'], '.3g')}</td>"
                    f"<td>{lo / size:.4g}–{hi / size:.4g}</td></tr>")
    spreads = ", ".join(f"{Design.param[k].spec.symbol} {kind} ±{units.fraction(w)}"
                        for k, (kind, w, *_) in both["spreads"].items())
    return (f"<div style='font-size:12px'><b>Under these tolerances</b> ({html.escape(spreads)};"
            f" {both['builds']} builds each, the same draws): the robust optimum is loaded."
            f"<table class='vr-table'><tr><th></th><th>inputs</th><th>{html.escape(label)} "
            f"[{html.escape(unit)}]</th><th>yield</th><th>5–95 %</th></tr>{''.join(rows)}"
            "</table>yield: builds passing every check without a warning.</div>")


class FindBest(pn.viewable.Viewer):
    """The sidebar card. ``on_found(result)`` loads the optimum (the explorer's);
    ``spreads()`` gives the Tolerances card's spreads for a search "under these
    tolerances"."""

    def __init__(self, on_found, spreads=None, **params):
        super().__init__(**params)
        self._on_found = on_found
        self._spreads = spreads or (lambda: {})
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        self.free = pn.widgets.MultiChoice(
            label="Free inputs", value=list(DEFAULT_FREE),
            options={axis_label(n).split(" [")[0] + f" ({n})": n for n in AXES}, **row)
        self.objective = pn.widgets.Select(label="Objective", options=list(OBJECTIVES),
                                           value="least peak FT", **row)
        self.limit = pn.widgets.TextInput(label="Peak-FT limit [dB] (optional)",
                                          placeholder="e.g. 20", **row)
        self.robust = pn.widgets.Checkbox(
            label="under these tolerances (the Tolerances card's spreads: the most builds "
                 "sound, 500 a candidate; ~20 s)", value=False, margin=(4, 10))
        self.run_button = pn.widgets.Button(label="Run the optimiser", color="primary",
                                            **row)
        self.progress = pn.indicators.Progress(active=True, value=-1, visible=False, height=6,
                                               sizing_mode="stretch_width", margin=(2, 10))
        self.message = message_line(name="best_message")
        self.result_text = HTML("", visible=False, margin=(2, 10),
                                        sizing_mode="stretch_width", name="best_result",
                                        styles={"font-size": "12px"})
        self.card = lazy_card("Find the best design", [
            HTML("Every check must pass (no failure, no warning); ranges are the "
                         "sliders'.", margin=(0, 10), styles={"font-size": "12px",
                                                              "color": "#444"}),
            self.free, self.objective, self.limit, self.robust, self.run_button, self.progress,
            self.message, self.result_text])
        self.job = Job(self._found, self._failed, self._busy, name="find best")
        self.run_button.on_click(lambda event: self.run(self._design))
        self._design: Design | None = None
        self.result = None

    def follow(self, design: Design) -> None:
        self._design = design

    def read(self) -> tuple[tuple, str, dict]:
        """``(free, objective, targets)`` from the widgets.

        Raises
        ------
        ValueError
            No free input, an unknown one, or a limit that is not a number in [-200, 200] dB
            (and none where the objective needs it).
        """
        free = tuple(self.free.value or ())
        if not free:
            raise ValueError("free inputs: choose at least one (e.g. κ, α, β)")
        unknown = [n for n in free if n not in AXES]
        if unknown:
            raise ValueError(f"free inputs must be among {', '.join(AXES)}; got {unknown[0]!r}")
        if self.objective.value not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}; got "
                             f"{self.objective.value!r}")
        metric, needs_limit = OBJECTIVES[self.objective.value]
        limit = parse_peak_ft(self.limit.value, "peak-FT limit")
        targets = {}
        if limit is not None:
            targets["peak_ft_db"] = ("max", limit)
        elif needs_limit:
            raise ValueError("peak-FT limit: give one in dB for 'most power at a peak-FT "
                             "limit' (e.g. 20)")
        return free, metric, targets

    def run(self, design: Design | None) -> None:
        if design is None:
            return
        try:
            free, metric, targets = self.read()
        except ValueError as exc:
            self._say(str(exc))
            return
        frozen = design.copy()
        self.job.done_key = None
        if self.robust.value:
            try:
                spreads = dict(self._spreads())
            except ValueError as exc:
                self._say(f"tolerances: {exc}")
                return
            if not spreads:
                self._say("under these tolerances: set a spread in the Tolerances card first "
                          "(e.g. κ ±2 %, C ±5 %)")
                return
            if targets or metric == "peak_power_mean_w":
                self._say("under these tolerances: the builds' checks are the constraint; "
                          "choose least peak FT or largest FT reduction, without a limit")
                return
            from vibring_core.optima import side_by_side

            self._say(None)
            self.job.request((tuple(design.inputs().items()), free, metric, "robust",
                              tuple(sorted(spreads.items()))),
                             lambda: side_by_side(frozen, spreads, free=free,
                                                  objective=metric),
                             slow=True, doc=pn.state.curdoc)
            return
        self._say(None)
        self.job.request((tuple(design.inputs().items()), free, metric, tuple(targets.items())),
                         lambda: optimise(frozen, free=free, objective=metric,
                                          targets=targets),
                         slow=True, doc=pn.state.curdoc)

    def _say(self, message: str | None) -> None:
        say(self.message, message)

    def _busy(self, busy: bool) -> None:
        self.progress.visible = busy
        self.run_button.disabled = busy

    def _found(self, key, result) -> None:
        self.result = result
        self._describe()
        self._on_found(result)

    def _describe(self) -> None:
        """Say what was found (under these tolerances: both optima side by side), in the
        page's units."""
        result = self.result
        if isinstance(result, dict):
            self.result_text.object = robust_html(result, self.units)
        else:
            self.result_text.object = html.escape(describe(result, self.units), quote=False)
        self.result_text.visible = True

    #: The unit system results are said in (:meth:`set_units`).
    units = ENGINEERING

    def set_units(self, units: UnitSystem) -> None:
        """Say the last result again in ``units``."""
        if units is self.units:
            return
        self.units = units
        if getattr(self, "result", None) is not None:
            self._describe()

    def _failed(self, key, exc) -> None:
        self._say(str(exc))

    def __panel__(self):
        return self.card
