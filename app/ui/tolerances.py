"""Tolerances in the explorer: a spread per part, the Monte Carlo of the built design
(:func:`vibring_core.tolerance`), its 5-95 % band on plots (a) and (d), the yield in the
headline, and the circuits compared under the same spreads in one click.

The Monte Carlo runs on a worker thread (~0.5 s for 1000 builds of the report's circuit) and
follows the design: a move while it runs is computed next, and only the newest is drawn.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

import panel as pn

from vibring_core import Design, tolerance
from vibring_core.shunt import SHUNTS
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme
from app.ui.cards import lazy_card
from app.ui.widgets import HTML, LiveHTML, message_line, say
from app.ui.jobs import Job
from vibring_core.links import parse_peak_ft

#: The parts and environment a spread can be set for (``Spec.spread_stream``), in the order
#: they are declared and shown, with the symbol each is shown by (and what its spread
#: scatters in the ring as built, where that is not the input itself: ``α (k_cage)``).
INPUTS = tuple(n for n in Design.input_parameters() if n in Design.spread_inputs())
SYMBOLS = {n: (f"{p.spec.symbol} ({p.spec.spread_part})" if p.spec.spread_part
               else p.spec.symbol)
           for n, p in Design.input_parameters().items() if n in INPUTS}
#: Largest spread [%] and the range of the number of builds.
MAX_WIDTH_PERCENT = 100.0
SAMPLES = (10, 100_000)
DEFAULT_SAMPLES = 1000
#: Most builds × frequency points one page's Monte Carlo may evaluate (20 000 builds on the
#: default 2001-point grid, ~7 s and ~0.3 GB on this machine; more builds on a coarser grid).
#: The CLI (``vibring tolerance``) takes up to 1e6 builds.
PAGE_BUILD_POINTS = 20_000 * 2001


def page_cost_error(design: Design, request: Request, circuits: int = 1) -> str | None:
    """Why the page will not run ``request`` on ``design`` (builds × points × circuits over
    :data:`PAGE_BUILD_POINTS`), or ``None``."""
    cost = request.n * design.points * circuits
    if cost <= PAGE_BUILD_POINTS:
        return None
    most = PAGE_BUILD_POINTS // (design.points * circuits)
    return (f"builds: {request.n} builds × {design.points} frequency points"
            f"{f' × {circuits} circuits' if circuits > 1 else ''} is more than this page "
            f"evaluates ({PAGE_BUILD_POINTS:,} values); give at most {most} builds here, "
            f"or run vibring tolerance for more")


@dataclass(frozen=True)
class Request:
    """What to run: spreads (name → (kind, relative width)), builds, seed, peak-FT target."""

    spreads: tuple
    n: int
    seed: int
    target_db: float | None
    #: Each unit's circuit re-tuned by its rule to that unit's parts (else fixed as built).
    retune: bool = False

    def as_dict(self) -> dict:
        return dict(self.spreads)


def tolerance_key(design: Design, request: Request) -> tuple:
    return (tuple(design.inputs().items()), request)


def run(design: Design, request: Request):
    """The Monte Carlo of ``design`` (raises ``ValueError`` as :func:`vibring_core.tolerance`)."""
    return tolerance(design, request.as_dict(), n=request.n, seed=request.seed,
                     target_peak_ft_db=request.target_db, retune=request.retune)


def compare_circuits(design: Design, request: Request) -> dict:
    """The three circuits on this hardware, each tuned as the current one is (a hand-tuned
    design compares the optimal circuits), under the same spreads: label → Tolerance.
    Spreads of circuit parts a circuit lacks (L on a resistor) are left out for it."""
    if design.capacitance is None:
        low, high = Design.param["capacitance"].bounds
        raise ValueError(f"capacitance is needed to compare circuits: give the stack "
                         f"capacitance C in [{low:g}, {high:g}] F; got None")
    tuning = "optimal" if design.shunt_tuning == "manual" else design.shunt_tuning
    out = {}
    for kind in SHUNTS:
        other = design.copy(shunt=kind, shunt_tuning=tuning, resistance=None, inductance=None,
                            negative_capacitance=None)
        has = {"resistance": True, "inductance": kind == "resonant",
               "negative_capacitance": kind == "negative_capacitance"}
        spreads = {k: v for k, v in request.spreads if has.get(k, True)}
        out[f"{kind.replace('_', ' ')} · {tuning}"] = tolerance(
            other, spreads, n=request.n, seed=request.seed,
            target_peak_ft_db=request.target_db, retune=request.retune)
    return out


def spreads_text(request: Request, units: UnitSystem = ENGINEERING) -> str:
    """``κ normal ±2 %, C normal ±5 %``: the spreads as shown (``±0.02`` in SI)."""
    return ", ".join(f"{SYMBOLS[k]} {kind} ±{units.fraction(w)}" for k, (kind, w)
                     in request.spreads)


def yield_html(result, request: Request, units: UnitSystem = ENGINEERING) -> str:
    """The headline's yield line, its shares in ``units`` (percent, or fractions in SI)."""
    p = result.percentiles["peak_ft_db"]
    share = lambda v: units.fraction(v, ".1f")  # noqa: E731
    # The yield is the docs' and the robust search's: every check passing, no warning;
    # the share that only warns is said beside it, not in bold.
    parts = [f'<b id="yield">Yield: {share(result.yield_sound)}</b> of {result.n} builds pass '
             f"every check without a warning ({share(result.yield_checks)} with warnings "
             "allowed)"]
    if result.yield_target is not None:
        parts.append(f"{share(result.yield_target)} also meet peak FT ≤ "
                     f"{request.target_db:g} dB")
    parts.append(f"peak FT 5/50/95 %: {p[0]:.2f} / {p[1]:.2f} / {p[2]:.2f} dB")
    parts.append(f"spreads: {html.escape(spreads_text(request, units))}; seed {request.seed}; "
                 + ("circuit re-tuned per unit" if request.retune else
                    "circuit fixed as built"))
    return ('<div class="vr-headline" style="font-size:13px">'
            + "".join(f"<span>{x}</span>" for x in parts) + "</div>")


def comparison_html(results: dict, request: Request, units: UnitSystem = ENGINEERING) -> str:
    """The circuits under the same spreads, side by side (shares in ``units``)."""
    head = ("<tr><th>circuit</th><th>yield (checks)</th><th>yield (target)</th>"
            "<th>peak FT 5 %</th><th>50 %</th><th>95 %</th><th>95−5 %</th></tr>")
    rows = []
    for label, r in results.items():
        p = r.percentiles["peak_ft_db"]
        target = "—" if r.yield_target is None else units.fraction(r.yield_target, ".1f")
        rows.append(f"<tr><td>{html.escape(label)}</td>"
                    f"<td>{units.fraction(r.yield_checks, '.1f')}</td>"
                    f"<td>{target}</td><td>{p[0]:.2f} dB</td><td>{p[1]:.2f} dB</td>"
                    f"<td>{p[2]:.2f} dB</td><td>{p[2] - p[0]:.2f} dB</td></tr>")
    return ('<div style="font-size:13px;font-weight:bold;margin:2px 0 4px">Circuits under the '
            f'same spreads ({html.escape(spreads_text(request, units))}; {request.n} builds, '
            f'seed {request.seed})'
            '</div><table class="vr-checks vr-named" id="tolerance-comparison">' + head
            + "".join(rows) + "</table>")


class Tolerances(pn.viewable.Viewer):
    """The Tolerances card (sidebar), the yield line and the comparison table (main).

    ``on_result(result or None)`` draws or clears the bands (the explorer's plots).
    """

    def __init__(self, on_result, **params):
        super().__init__(**params)
        self._on_result = on_result
        small = dict(margin=(2, 4), sizing_mode="stretch_width")
        #: The unit system spreads are typed and said in (:meth:`set_units`).
        self.units = ENGINEERING
        self._relabelling = False
        self.comparison_of = None  # (request, results) of the comparison shown
        self.kinds, self.widths, rows = {}, {}, []
        for name in INPUTS:
            self.kinds[name] = pn.widgets.Select(label=f"{SYMBOLS[name]} spread",
                                                 options=["normal", "uniform"], value="normal",
                                                 width=120, margin=(2, 4, 2, 8))
            self.widths[name] = pn.widgets.FloatInput(
                value=0.0, start=0.0, width=130, margin=(2, 4),
                **self._width_settings(name, self.units))
            rows.append(pn.Row(self.kinds[name], self.widths[name], margin=0))
        self.samples = pn.widgets.IntInput(label="Builds (samples)", value=DEFAULT_SAMPLES,
                                           start=SAMPLES[0], end=SAMPLES[1], **small)
        self.seed = pn.widgets.IntInput(label="Seed", value=0, start=0, end=2**31 - 1, **small)
        self.target = pn.widgets.TextInput(label="Peak-FT target [dB] (optional)",
                                           placeholder="e.g. 20", **small)
        self.retune = pn.widgets.Checkbox(
            label="Re-tune each unit's circuit (its rule, to that unit's parts)", value=False,
            **small)
        self.show = pn.widgets.Toggle(label="Show band and yield", color="primary", **small)
        self.compare_button = pn.widgets.Button(
            label="Compare circuits under these spreads", color="light", **small)
        self.message = message_line(name="tolerance_message")
        self.progress = pn.indicators.Progress(active=True, value=-1, visible=False, height=6,
                                               sizing_mode="stretch_width", margin=(2, 10))
        self.intro = HTML(self._intro(), margin=(0, 10),
                                  styles={"font-size": "12px", "color": "#444"})
        self.card = lazy_card("Tolerances", [
            self.intro,
            *rows, self.samples, self.seed, self.target, self.retune, self.show,
            self.compare_button,
            self.progress, self.message])
        own = dict(sizing_mode="stretch_width", stylesheets=[theme.CSS])
        # Always in the page, empty until a run: a line appearing (``visible``) made BokehJS lay
        # the whole page out again, ~160 ms of the first yield's time in the browser.
        self.yield_line = LiveHTML("", name="yield_line", margin=(0, 10), **own)
        self.comparison = LiveHTML("", name="tolerance_comparison", margin=(4, 10),
                                   visible=False, **own)
        self.job = Job(self._computed, self._failed, self._busy, name="tolerance")
        self.compare_job = Job(self._compared, self._failed, self._busy,
                               name="tolerance comparison")
        self._busy_count = 0
        self._design: Design | None = None
        self.request: Request | None = None
        self.result = None
        for w in (*self.kinds.values(), *self.widths.values(), self.samples, self.seed,
                  self.target, self.retune, self.show):
            w.param.watch(lambda event: self._changed(), "value")
        self.compare_button.on_click(lambda event: self.compare())

    # -- units ------------------------------------------------------------------------
    def _intro(self) -> str:
        return ("Spread per part, relative: σ for normal, half-range for uniform "
                f"[{self.units.fraction_unit}]. The design is built once; each build scatters.")

    @staticmethod
    def _width_settings(name: str, units: UnitSystem) -> dict:
        """A spread box's label, largest value and step in ``units`` (% or a fraction)."""
        size = units.fraction_size
        return dict(label=f"{SYMBOLS[name]} width [{units.fraction_unit}]",
                    end=MAX_WIDTH_PERCENT / 100.0 / size, step=0.01 / size)

    def set_units(self, units: UnitSystem) -> None:
        """Spreads typed and said in ``units``: each box restated (the same spreads: nothing
        runs again), the yield line and the comparison said again."""
        if units is self.units:
            return
        old, self.units = self.units, units
        self._relabelling = True
        try:
            for name, w in self.widths.items():
                value = w.value
                if value is not None and math.isfinite(value):
                    value = float(f"{value * old.fraction_size / units.fraction_size:.12g}")
                w.param.update(value=value, **self._width_settings(name, units))
        finally:
            self._relabelling = False
        self.intro.object = self._intro()
        if self.result is not None and self.request is not None:
            self.yield_line.object = yield_html(self.result, self.request, units)
        if self.comparison_of is not None:
            self.comparison.object = comparison_html(*self.comparison_of, units)

    # -- inputs -----------------------------------------------------------------------
    def read(self) -> Request:
        """The request from the widgets.

        Raises
        ------
        ValueError
            A spread outside [0, 100] % ([0, 1] in SI), builds or seed out of range, a target
            that is not a finite number (each named, with the range and the value).
        """
        spreads = []
        size, unit = self.units.fraction_size, self.units.fraction_unit
        most = MAX_WIDTH_PERCENT / 100.0 / size
        for name in INPUTS:
            width = self.widths[name].value
            if width is None:
                continue
            width = float(width)
            if not (math.isfinite(width) and 0.0 <= width <= most):
                raise ValueError(f"spread of {name} must be in [0, {most:g}]"
                                 f"{' %' if unit == '%' else ''}; got {width:g}")
            if width > 0.0:
                kind = self.kinds[name].value
                if kind not in ("normal", "uniform"):
                    raise ValueError(f"spread kind of {name} must be normal or uniform; got "
                                     f"{kind!r}")
                spreads.append((name, (kind, float(f"{width * size:.12g}"))))
        n = self.samples.value
        if n is None or not SAMPLES[0] <= int(n) <= SAMPLES[1]:
            raise ValueError(f"builds must be an integer in [{SAMPLES[0]}, {SAMPLES[1]}]; got "
                             f"{n}")
        seed = self.seed.value
        if seed is None or not 0 <= int(seed) < 2**31:
            raise ValueError(f"seed must be an integer in [0, 2147483647]; got {seed}")
        target = parse_peak_ft(self.target.value, "peak-FT target")
        if not spreads:
            raise ValueError(f"set at least one spread above 0 (e.g. C "
                             f"{self.units.fraction(0.05)}) to run the tolerance analysis")
        return Request(tuple(spreads), int(n), int(seed), target, bool(self.retune.value))

    def _request(self) -> Request | None:
        """The widgets' request, or ``None`` with the reason shown beside them."""
        try:
            request = self.read()
        except ValueError as exc:
            self._say(str(exc))
            return None
        self._say(None)
        return request

    def _say(self, message: str | None) -> None:
        say(self.message, message)

    def _changed(self) -> None:
        if self._relabelling:  # the same spreads restated in other units
            return
        if self._design is not None:
            self.follow(self._design)

    # -- following the design ---------------------------------------------------------
    def follow(self, design: Design) -> None:
        """Run (or re-run) the Monte Carlo of ``design`` when the band is shown."""
        self._design = design
        if not self.show.value:
            if self.result is not None or self.yield_line.object:
                self.result = None
                self.job.wanted = None
                self.yield_line.object = ""
                self._on_result(None)
            return
        request = self._request()
        if request is None:
            return
        refused = page_cost_error(design, request)
        if refused:
            self._say(refused)
            return
        key = tolerance_key(design, request)
        if key == self.job.wanted:
            return
        frozen = design.copy()
        self.job.request(key, lambda: (request, run(frozen, request)), slow=True,
                         doc=pn.state.curdoc)

    def compare(self) -> None:
        """Run the three circuits under the same spreads and show them side by side."""
        if self._design is None:
            return
        request = self._request()
        if request is None:
            return
        refused = page_cost_error(self._design, request, circuits=len(SHUNTS))
        if refused:
            self._say(refused)
            return
        frozen = self._design.copy()
        self.compare_job.done_key = None
        self.compare_job.request(("compare", tolerance_key(frozen, request)),
                                 lambda: (request, compare_circuits(frozen, request)),
                                 slow=True, doc=pn.state.curdoc)

    def _busy(self, busy: bool) -> None:
        self._busy_count = max(self._busy_count + (1 if busy else -1), 0)
        visible = self._busy_count > 0
        if self.progress.visible != visible:
            self.progress.visible = visible

    def _computed(self, key, outcome) -> None:
        request, result = outcome
        self.request, self.result = request, result
        with pn.io.hold():
            self.yield_line.object = yield_html(result, request, self.units)
            self._on_result(result)

    def _compared(self, key, outcome) -> None:
        request, results = outcome
        self.comparison_of = (results, request)
        self.comparison.object = comparison_html(results, request, self.units)
        self.comparison.visible = True

    def _failed(self, key, exc) -> None:
        self._say(str(exc))

    def __panel__(self):
        return self.card
