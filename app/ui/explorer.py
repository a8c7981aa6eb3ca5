"""The vibration-ring design explorer: a Panel app over vibring_core.

Run with ``vibring serve`` or ``panel serve app/ui/explorer.py``.
"""

from __future__ import annotations

import html
import logging
import urllib.parse
import weakref

import panel as pn
import param

from vibring_core.design import Design
from vibring_core.ring import DESIGN_INPUTS_REPLACED, Ring
from vibring_core.units import UNIT_SYSTEMS, unit_system
from app.patches import bokehjs
from app.ui import steps, theme
from app.ui.controls import Controls, description, label
from app.ui.design_map import DesignMap
from app.ui.map_settings import MapSettings
from app.ui.downloads import Downloads
from app.ui.figures import frozen, share_stateless
from app.ui.widgets import HTML, LiveHTML, message_line, say
from vibring_core.links import link_text, parse_query, parse_ring_query, query_text
from app.ui.named import MAX_FILE_BYTES as NAMED_MAX_FILE_BYTES
from app.ui.named_card import NAMED_FILE_LABEL, NamedDesigns
from app.ui.lost_server import install_lost_server_notice
from app.ui.upload_guard import install_upload_guard
from app.ui.plots import NAMED, SpectraPlots
from app.ui.measured import NAME as CALIBRATED
from app.ui.measured import MeasuredData, measured_points
from app.ui.ring_entry import RingEntry, parse_ring_text
from app.ui.sensitivity import SensitivityPanel
from app.ui.state import PRESETS, RING_EDITABLE, ExplorerState, Outcome
from app.ui.tolerances import Tolerances
from app.ui.find_best import NAME as OPTIMUM
from app.ui.find_best import ROBUST_NAME as ROBUST_OPTIMUM
from app.ui.find_best import FindBest
from app.ui.front_card import FrontCard
from app.ui.summary import SummaryPanel, named_table_html
from app.ui.viewport import Viewport

TITLE = "vibring · vibration-ring design explorer"
#: The source of every equation, table and figure number on the page.
REPORT_CITATION = ("Model: <i>The Vibration Ring</i>, NASA Seedling Fund Phase 1 Final "
                   "Report; eq, Table and Fig. numbers cite it.")
log = logging.getLogger("vibring.explorer")


def units_title_html(problem: str | None) -> str:
    """The units switch's title, and a link's refused units value under it (escaped)."""
    title = ("<b>Units</b> <span style='font-size:12px;color:#444'>of the page, its plotted "
             "data and report; links stay SI. Engineering: N/µm, µm/N, µF, mH, mW, mm, "
             "kV/mm, spreads in %; SI: N/m, m/N, F, H, W, m, V/m, spreads as fractions."
             "</span>")
    if not problem:
        return title
    return (f'{title}<div role="alert" style="color:#A3190B;font-size:12px">⚠ '
            f'{html.escape(problem, quote=False)}</div>')


class Explorer(pn.viewable.Viewer):
    """Sidebar controls, five plots, headline and checks, presets, pinning and downloads."""

    state = param.ClassSelector(class_=ExplorerState)

    #: Every explorer alive in this process (weakly held): a closed session's must go.
    live: "weakref.WeakSet[Explorer]" = weakref.WeakSet()
    #: How many explorers this process has built.
    built = 0

    def __init__(self, query: dict | None = None, defer: bool = False, **params):
        """The explorer of a link's ``query`` (``None``: the default design). With ``defer``
        (a live session's page), the parts below the fold are built by :meth:`show_rest`,
        after the page's first paint, not before its first byte."""
        params.setdefault("state", ExplorerState())
        super().__init__(**params)
        Explorer.live.add(self)
        Explorer.built += 1
        self._url_callback = None
        ring_error = None
        if query:  # a shared link: keep every valid value, explain every rejected one
            values, errors = parse_query(query, type(self.state.design))
            self.state.apply(values)
            self.state.errors = {**{k: f"Link value ignored, kept the default: {msg}"
                                    for k, msg in self.state.errors.items()}, **errors}
            ring, ring_error = parse_ring_query(query)
            if ring is not None:  # a link to a ring as built
                try:
                    self.state.set_ring(ring)
                except ValueError as exc:
                    ring_error = f"Link's ring: {exc}; the design is shown instead."
        units_error = None
        if query and "units" in query:  # a view setting of a link: units=SI
            try:
                self.state.units = unit_system(link_text(query["units"])).name
            except ValueError as exc:
                units_error = f"Link value units: {exc}; kept engineering units."
        self._query = query or {}
        #: The map's settings, the link's read now: the page's URL is written from them
        #: (:meth:`_write_url`) before the map itself is built (:meth:`build_rest`).
        self.map_settings = MapSettings()
        self._map_errors = self.map_settings.from_query(self._query) if self._query else {}
        self.summary = SummaryPanel()
        self.plots = SpectraPlots(defer=defer)
        #: Whether the parts below the fold exist yet (:meth:`build_rest`).
        self.rest_built = False
        self._rest_steps_done = 0
        #: Whether :meth:`show_rest` has begun.
        self._showing = False
        self.controls = Controls(self.state.design, self._apply)
        self.controls.show_errors(self.state.errors)
        self.ring_entry = RingEntry(self.evaluate_ring, self.fill_ring, self.back_to_design)
        self.ring_entry.said(ring_error)
        self.measured = MeasuredData(self.show_measured, self.load_calibrated,
                                     self.calibration_start)
        self._presets = {key: pn.widgets.Button(label=label, color="light",
                                                sizing_mode="stretch_width", margin=(2, 8))
                         for key, (label, _, _) in PRESETS.items()}
        self._presets["reset"] = pn.widgets.Button(label="Reset", color="light",
                                                   sizing_mode="stretch_width", margin=(2, 8))
        for key, button in self._presets.items():
            button.on_click(lambda event, key=key: self.load_preset(key))
        self.pin_button = pn.widgets.Button(label="Pin as reference", color="primary",
                                            sizing_mode="stretch_width", margin=(2, 8))
        self.unpin_button = pn.widgets.Button(label="Clear reference", color="light",
                                              sizing_mode="stretch_width", margin=(2, 8),
                                              disabled=True)
        self.pin_button.on_click(lambda event: self.pin())
        self.unpin_button.on_click(lambda event: self.unpin())
        self.compare_toggle = pn.widgets.Toggle(
            label="Compare shunts (resistive, resonant, −C_n)", color="light",
            sizing_mode="stretch_width", margin=(2, 8))
        self.compare_toggle.param.watch(lambda event: self.compare(event.new), "value")
        self.compare_message = message_line()
        self.compare_table = LiveHTML("", name="compare_table", margin=(4, 10),
                                      sizing_mode="stretch_width", stylesheets=[theme.CSS],
                                      visible=False)
        self.named = NamedDesigns(self.state, on_change=lambda: self.refresh(update_url=False),
                                  on_load=self.load_named)
        #: The page's unit system (a view setting: ``units=SI`` in a link).
        self.units_switch = pn.widgets.RadioButtonGroup(
            label="Units", options=list(UNIT_SYSTEMS), value=self.state.units, color="light",
            sizing_mode="stretch_width", margin=(2, 8))
        self.units_switch.param.watch(lambda event: self.set_units(event.new), "value")
        # Its title says a link's refused units value too (one pane, not a message line
        # more in every page).
        self.units_title = HTML(units_title_html(units_error), name="units_title",
                                        margin=(10, 8, 0, 8))
        self.viewport = Viewport()
        self.narrow = False
        #: The sidebar below the design's controls, filled by :meth:`show_rest`.
        self._rest = pn.Column(sizing_mode="stretch_width", margin=0)
        self._build_main()
        if defer:  # the plots' figures share what they can now; the rest's, when built
            share_stateless(*self.plots.figures.values())
        else:
            self.build_rest(catch_up=False)  # what follows covers them
        if self.state.units != "engineering":  # a link's: the views speak it from the start
            self._speak(self.state.unit_system)
        if self.state.ring is not None:
            self.show_ring_mode()
        self.refresh(update_url=False)

    def build_rest(self, catch_up: bool = True) -> None:
        """Build the parts below the fold (once): the design map, the sensitivities, the
        Tolerances, Find best and front cards and the exports. A live page builds them after
        its first paint (:meth:`show_rest`, a part at a time): ~1/3 of a page's build on the
        server, and the answer to its first request comes that much sooner."""
        while not self.rest_built:
            self._build_rest_step(catch_up)

    def _build_rest_step(self, catch_up: bool = True) -> None:
        """The next of :meth:`build_rest`'s steps (25-100 ms each here, idle)."""
        step = self._rest_steps_done
        self._rest_steps_done += 1
        if step == 0:
            self.design_map = DesignMap(on_pick=self.pick, settings=self.map_settings)
            self.design_map.show_settings(self._map_errors)
            # The link follows the map's settings (its axes, ranges, metric, shown).
            settings = self.map_settings
            settings.param.watch(lambda *events: self._schedule_url(),
                                 [n for n in settings.param if n != "name"])
        elif step == 1:
            self.sensitivity = SensitivityPanel()
            self.tolerances = Tolerances(on_result=self._tolerance_result)
        elif step == 2:
            self.find_best = FindBest(on_found=self.load_optimum, spreads=self.tolerance_spreads)
            self.front_card = FrontCard(on_pick=self._apply)
            self.export = Downloads(self.state, self.plots, self.tolerances, self.sensitivity)
        elif step == 3:
            self.plots.add(beside=self.design_map, extra=[self.summary.derived, self.sensitivity])
            self.plots.build_views(most=2)
        elif step == 4:
            self.plots.build_views()
        elif step == 5:
            share_stateless(*self.plots.figures.values(), self.design_map.view.figure,
                            self.sensitivity.view.figure)
            self._yield_cell.objects = [self.tolerances.yield_line]
        else:
            self._main_rest = [self.tolerances.comparison, self.compare_table,
                               self.named.table]
            self.rest_built = True
            if catch_up:  # built after the explorer: they follow its units, ring and design
                with pn.io.hold():
                    if self.state.units != "engineering":
                        self._speak_rest(self.state.unit_system)
                    if self.state.ring is None:
                        self._follow()
                    else:
                        self._show_analyses(False)

    # -- actions -------------------------------------------------------------------------
    def _apply(self, changes: dict) -> None:
        """A widget changed: the state takes it; the plots, summary and URL follow. Only a
        rejected value is written back (the widget shows the last good one)."""
        self._show(self.state.apply(changes))

    def load_preset(self, key: str) -> None:
        self._show(self.state.load_preset(key))
        if key == "reset":  # the reference is cleared with everything else
            self.unpin_button.disabled = True

    def _show(self, outcome: Outcome) -> None:
        with pn.io.hold():
            self.controls.show_errors(self.state.errors)  # with the value as received
            self.controls.show_values(self.state.shown_design(), outcome.touched)
            if self.state.ring is None:
                self.controls.show_applicable(self.state.design)
            else:
                self.ring_entry.show(self.state.ring, self.state.spectra,
                                     self.state.unit_system)
            if outcome.changed:
                self.refresh(update_url=True)

    # -- the ring as built -----------------------------------------------------------------
    def evaluate_ring(self, text: str) -> None:
        """Evaluate the ring the box's JSON gives (its message beside the box if it does not
        make one, the last good state kept)."""
        try:
            self.state.set_ring(parse_ring_text(text))
        except ValueError as exc:
            self.ring_entry.said(str(exc))
            return
        self.ring_entry.said(None)
        self._ring_changed()

    def fill_ring(self) -> None:
        """The box gets the ring this design builds (to edit part by part)."""
        import json

        ring, _ = self.state.design.build()
        self.ring_entry.text.value = json.dumps(ring.to_dict(), indent=1)
        self.ring_entry.said(None)

    def back_to_design(self) -> None:
        self.state.set_ring(None)
        self.ring_entry.said(None)
        self._ring_changed()

    def _ring_changed(self) -> None:
        with pn.io.hold():
            self.show_ring_mode()
            self.refresh(update_url=True)

    def show_ring_mode(self) -> None:
        """Hide the controls a ring's parts replace while it is evaluated (they would show a
        design the page is not showing); show them again after."""
        ring = self.state.ring
        for name in DESIGN_INPUTS_REPLACED:
            row = self.controls.rows.get(name)
            if row is None or ring is None:
                continue
            shared = name in RING_EDITABLE  # its control moves the ring's part
            if row.visible != shared:
                row.visible = shared
        if ring is not None:
            self.controls.show_values(self.state.shown_design(), RING_EDITABLE)
        if ring is None:
            for name in DESIGN_INPUTS_REPLACED:
                row = self.controls.rows.get(name)
                if row is not None and name not in Design.CIRCUIT_VALUES and not row.visible:
                    row.visible = True
            self.controls.show_applicable(self.state.design)
        self.controls.show_cards()
        if self.rest_built:
            self._show_analyses(ring is None)
        if ring is not None:
            self.plots.set_bands(None)
        self.ring_entry.show(ring, self.state.spectra, self.state.unit_system)

    def _show_analyses(self, shown: bool) -> None:
        """The map, the tolerances, the sensitivities and the optimiser analyse a design: with
        a ring given by its parts they are put away (nothing of another ring is shown)."""
        for view in (self.design_map.card, self.design_map.view.layout, self.tolerances.card,
                     self.find_best.card, self.front_card.card, self.sensitivity.layout):
            if view.visible != shown:
                view.visible = shown

    # -- measured data -------------------------------------------------------------------
    def show_measured(self, records) -> None:
        """The records' ring tests as points on plots (c) and (e)."""
        with pn.io.hold():
            self.plots.set_measured(measured_points(records) if records else None)

    def calibration_start(self):
        """The fit's first guess and fixed parts (the ring on screen: the one evaluated, or
        the one this design builds) and the driveline the calibrated ring goes in."""
        from vibring_core.ring import DRIVELINE_INPUTS, Driveline

        ring = self.state.ring if self.state.ring is not None else self.state.design.build()[0]
        values = self.state.design.inputs()
        return ring, Driveline(**{n: values[n] for n in DRIVELINE_INPUTS})

    def load_calibrated(self, fit) -> None:
        """The fit's ring becomes the ring as built and the named design "calibrated"."""
        try:
            self.state.set_ring(fit.ring)
        except ValueError as exc:
            self.measured.say(f"the calibrated ring cannot be evaluated here: {exc}")
            return
        self.state.named.pop(CALIBRATED, None)
        self._ring_changed()
        self.save_named(CALIBRATED)

    def pick(self, x: float, y: float) -> None:
        """A click on the map: the design moves to ``(x, y)`` [SI] of its two axes (4
        significant digits, inside the map's ranges)."""
        s = self.design_map.settings
        values = {}
        for name, value, (low, high) in ((s.x, x, s.x_range), (s.y, y, s.y_range)):
            value = float(f"{min(max(value, low), high):.4g}")
            p = type(self.state.design).param[name]
            values[name] = int(round(value)) if isinstance(p.default, int) else value
        self._apply(values)

    def compare(self, on: bool) -> None:
        """Overlay the three shunt circuits on the current hardware, with their numbers side
        by side (or stop); without a capacitance, say why beside the button."""
        try:
            self.state.compare(on)
        except ValueError as exc:
            say(self.compare_message, str(exc))
            self.compare_toggle.value = False
            return
        self.compare_message.visible = False
        self.refresh(update_url=False)

    def pin(self) -> None:
        self.state.pin()
        self.unpin_button.disabled = False
        self.refresh(update_url=False)

    def unpin(self) -> None:
        self.state.unpin()
        self.unpin_button.disabled = True
        self.refresh(update_url=False)

    # -- named designs ---------------------------------------------------------------------
    def save_named(self, name: str, replace: bool = True) -> None:
        """Keep the current design under ``name`` (:meth:`NamedDesigns.save`)."""
        self.named.save(name, replace)

    def load_named(self, name: str | None) -> None:
        kept = self.state.named.get(name)
        if isinstance(kept, Ring):  # a ring as built (a calibrated prototype): evaluated
            self.state.set_ring(kept)
            self._ring_changed()
            return
        if kept is not None:
            if self.state.ring is not None:  # a design: back from the ring first
                self.state.set_ring(None)
                self.show_ring_mode()
            self._show(self.state.load_named(name))

    def remove_named(self, name: str | None) -> None:
        self.named.remove(name)

    def read_named(self, data: bytes | None) -> None:
        """Add the designs of an uploaded named-designs file (:meth:`NamedDesigns.read`)."""
        self.named.read(data)

    def set_units(self, name: str) -> None:
        """Show the page in the unit system ``name`` (``"engineering"`` or ``"SI"``): every
        control, plot, map, card, table and message restated in one batched update; the
        design, its results and every run's result stay (nothing is computed again but the
        text). The link carries ``units=SI``; the downloads and the report follow."""
        units = unit_system(name)
        # One walk of Bokeh's model graph for the whole switch, not one per new model (a
        # slider's number format and each tooltip are models: 13 walks, ~1.3 s on the server).
        with pn.io.hold(), frozen(self.plots.views["ft"].figure):
            self.state.units = units.name
            if self.units_switch.value != units.name:
                self.units_switch.value = units.name
            if self.units_title.object != units_title_html(None):
                self.units_title.object = units_title_html(None)
            self._speak(units)
            self.refresh(update_url=True)

    def _speak(self, units) -> None:
        """Every view in ``units`` (the text the next :meth:`refresh` does not redraw)."""
        self.controls.set_units(units, self.state.shown_design())
        self.plots.set_units(units)
        if self.rest_built:
            self._speak_rest(units)
        self.measured.set_units(units)
        if self.state.ring is not None:
            self.ring_entry.show(self.state.ring, self.state.spectra, units)

    def _speak_rest(self, units) -> None:
        """:meth:`_speak` for the parts below the fold (:meth:`build_rest`)."""
        self.design_map.set_units(units)
        self.sensitivity.set_units(units)
        self.tolerances.set_units(units)
        self.find_best.set_units(units)
        self.front_card.set_units(units)

    def refresh(self, update_url: bool = True) -> None:
        """Redraw everything from the state in one batched update (last good state)."""
        s = self.state
        units = s.unit_system
        with pn.io.hold():
            named = s.named_results()
            traces = dict(zip(NAMED, ((name, spectra) for name, (spectra, _) in named.items())))
            self.plots.update(s.spectra, {**s.overlays(), **traces}, s.reference_spectra())
            self.summary.update(s.spectra, s.checks, units)
            self.named.draw(s.spectra, s.checks, named)
            if self.compare_toggle.value != s.compare_shunts:
                self.compare_toggle.value = s.compare_shunts  # a preset or a cleared C
            if s.compare_shunts or self.compare_table.visible:
                if s.compare_shunts:
                    table = named_table_html(s.spectra, s.checks, s.shunt_comparison(),
                                             title="Shunt circuits on this hardware",
                                             units=units)
                    if self.compare_table.object != table:
                        self.compare_table.object = table
                self.compare_table.visible = s.compare_shunts
            if s.ring is None and self.rest_built:  # they analyse a design (its build)
                self._follow()
        if update_url:
            self._schedule_url()

    def _follow(self) -> None:
        """The parts that analyse a design follow the state's (:meth:`refresh`)."""
        s = self.state
        self.design_map.follow(s.design, self.marked_designs())
        self.sensitivity.follow(s.design)
        self.tolerances.follow(s.design)
        self.find_best.follow(s.design)
        self.front_card.follow(s.design, s.spectra)

    def load_optimum(self, result) -> None:
        """The optimiser's result: load its free inputs and keep it as the named design
        "optimum" (replacing an earlier one): a trace, a table row and a map marker. Under
        tolerances (a side-by-side dict): the robust optimum, kept as "robust optimum"."""
        if isinstance(result, dict):
            self._apply(dict(result["robust_optimum"]["inputs"]))
            self.state.named.pop(ROBUST_OPTIMUM, None)
            self.save_named(ROBUST_OPTIMUM)
            return
        free = result.record.get("free", ())
        self._apply({n: getattr(result.design, n) for n in free})
        self.state.named.pop(OPTIMUM, None)
        self.save_named(OPTIMUM)

    def tolerance_spreads(self) -> dict:
        """The Tolerances card's spreads as set in its widgets (name → (kind, width))."""
        return self.tolerances.read().as_dict()

    def _tolerance_result(self, result) -> None:
        """The Monte Carlo of the design on screen finished (or was switched off): shade the
        bands on plots (a) and (d), and let the sensitivities use the spreads."""
        self.plots.set_bands(result)
        widths = {} if result is None else {k: (w, "relative") for k, (_, w) in
                                            self.tolerances.request.spreads}
        spreads = {} if result is None else self.tolerances.request.as_dict()
        if widths != self.sensitivity.tolerances or spreads != self.sensitivity.spreads:
            self.sensitivity.tolerances = widths
            self.sensitivity.spreads = spreads  # the Sobol indices under these spreads
            self.sensitivity.follow(self.state.design)

    def marked_designs(self) -> dict[str, Design]:
        """The pinned and named designs (label → design), as the map marks them."""
        out = {"pinned": self.state.reference} if self.state.reference is not None else {}
        out.update({k: v for k, v in self.state.named.items() if isinstance(v, Design)})
        return out

    #: The URL follows the design once a drag pauses, not on every step (history stays clean
    #: and the update path stays short).
    URL_DELAY_MS = 250

    def _schedule_url(self) -> None:
        location, doc = pn.state.location, pn.state.curdoc
        if location is None:
            return
        if doc is None or doc.session_context is None:
            self._write_url(location)
            return
        if self._url_callback is not None:
            try:
                doc.remove_timeout_callback(self._url_callback)
            except ValueError:  # already ran
                pass
        self._url_callback = doc.add_timeout_callback(lambda: self._write_url(location),
                                                      self.URL_DELAY_MS)

    def _write_url(self, location) -> None:
        self._url_callback = None
        # The whole query is written (not merged into the old one): a key the design no longer
        # carries (a cleared C, a grid back at its default) leaves the URL too.
        query = {k: query_text(v) for k, v in self.state.query().items()}
        # The map's settings, built or not: building the rest here, in one piece, held the
        # server's loop 0.1-0.5 s for a user who moved a slider before it had arrived.
        query.update(self.map_settings.query())
        if self.state.units != "engineering":  # a view setting; the values stay SI
            query["units"] = self.state.units
        location.search = "?" + urllib.parse.urlencode(query)

    # -- layout --------------------------------------------------------------------------
    def sidebar(self) -> list:
        """The sidebar: the units and the design's first :data:`FIRST_PAINT_CARDS` cards of
        controls at first paint, then the rest (:meth:`show_rest`)."""
        return [self.units_title, self.units_switch,
                *self.controls.cards[:FIRST_PAINT_CARDS], self._rest]

    def rest_of_sidebar(self) -> list:
        """What the sidebar holds below the fold: the design's other controls, then the
        rest."""
        section = dict(margin=(10, 8, 0, 8))
        return [
            *self.controls.cards[FIRST_PAINT_CARDS:],
            self.ring_entry.card,
            self.measured.card,
            self.design_map.card,
            self.tolerances.card,
            self.find_best.card,
            self.front_card.card,
            HTML("<b>Presets</b> (report Tables 1, 8, 10)", **section),
            *self._presets.values(),
            HTML("<b>Compare</b>", **section),
            self.pin_button, self.unpin_button, self.compare_toggle, self.compare_message,
            *self.named.sidebar(),
            HTML("<b>Export</b> (JSON and spectra CSV in SI units, as the CLI; the "
                         "plotted data and the report in the page's)", **section),
            *self.export.buttons,
        ]

    def main(self) -> list:
        return [self._main]

    def _build_main(self) -> None:
        self._checks = pn.Column(
            HTML(f"<b>Design checks</b><div style='font-size:11px;color:#555'>"
                         f"{REPORT_CITATION}</div>", margin=(4, 10, 0, 10)),
            self.summary.checks, width=340, margin=(0, 0, 0, 6),
            styles={"border-left": "1px solid #ddd", "flex": "0 0 auto"})
        # The checks beside the plots, wrapping under them on a phone: nothing moves between
        # layouts (see SpectraPlots).
        self._body = pn.FlexBox(self.plots, self._checks, flex_wrap="nowrap",
                                sizing_mode="stretch_width")
        # The tables under the plots follow the first paint (:meth:`show_rest`) into a column
        # there from the start (added to the main column itself, they pushed the checks
        # beside the plots off the page in BokehJS's layout).
        self._under = pn.Column(sizing_mode="stretch_width", margin=0)
        # The tolerance run's yield line, in its place from the start (its card's part).
        self._yield_cell = pn.Column(sizing_mode="stretch_width", margin=0)
        self._main = pn.Column(self.viewport, self.summary.headline,
                               self._yield_cell, self._body, self._under,
                               sizing_mode="stretch_width")
        self.viewport.param.watch(lambda event: self.set_narrow(self.viewport.narrow), "width")

    def show_rest(self) -> None:
        """Put what is below the fold in the page (once): the sidebar's cards (the design's
        controls after the first :data:`FIRST_PAINT_CARDS`, then the others), presets,
        comparison, named designs and exports, the design numbers and the sensitivities, the
        tables under the plots. Everything exists in Python from the start (the explorer sets
        it; a link's messages are in it); it reaches the browser once the page reports its first paint
        (:func:`create_app`: :attr:`~app.ui.viewport.Viewport.painted`), so the first page
        builds, sends and lays out ~150 fewer models before the headline shows.

        In a live session this is done a step at a time (:func:`app.ui.steps.run_in_steps`:
        each step 25-100 ms here, idle, with the server's loop free between them): built in
        one piece (~430 ms idle, twice that on a loaded machine) it held every other user
        of the process that long each time someone joined (``benchmarks/joins.py``: another
        page's κ updates during joins, p95 501-824 → 212-402 ms in three runs)."""
        if self._showing:
            return
        self._showing = True
        steps.run_in_steps(pn.state.curdoc, self._rest_in_steps())

    def _rest_in_steps(self):
        """:meth:`show_rest`'s work, a step per ``yield``: the parts built, then put in the
        page a few parts a step."""
        while not self.rest_built:
            self._build_rest_step()
            yield True
        sidebar = self.rest_of_sidebar()
        # The sidebar grows in three steps (~35-60 ms each here; in two they took 110-120 ms
        # each on a loaded server): the controls and the first cards, to the Tolerances card,
        # then the rest.
        for card in (self.measured.card, self.tolerances.card, None):
            self._rest.objects = sidebar if card is None else sidebar[:sidebar.index(card) + 1]
            yield True
        self._under.objects = list(self._main_rest)
        # The plots' cells filled a few a step, each step one walk of the page's models (the
        # first plot is in the page), ended before the held events go out: a patch sent
        # while frozen defines the new models, and once thawed Bokeh counts them as new
        # still, so the next patch defined them again.
        for part in self.plots.extra_parts():
            yield True
            with frozen(self.plots.views["ft"].figure):
                part()

    def set_narrow(self, narrow: bool) -> None:
        """One column on a phone (plots stacked, the checks under them), two on a desktop."""
        if narrow == self.narrow:
            return
        self.narrow = narrow
        with pn.io.hold():
            self.plots.set_columns(1 if narrow else 2)
            self._body.flex_wrap = "wrap" if narrow else "nowrap"
            if narrow:  # the checks take a line of their own under the plots
                self._checks.param.update(width=None, sizing_mode="stretch_width",
                                          min_width=300, margin=(8, 0, 0, 0),
                                          styles={"flex": "1 1 100%"})
            else:
                self._checks.param.update(sizing_mode="fixed", width=340, min_width=None,
                                          margin=(0, 0, 0, 6),
                                          styles={"border-left": "1px solid #ddd",
                                                  "flex": "0 0 auto"})

    def __panel__(self):
        self.show_rest()
        return pn.Row(pn.Column(*self.sidebar(), width=330), self._main)


#: The cards of controls the first paint holds: what a 1600×1000 window shows of the sidebar
#: (the stack and shunt, the circuit, the cage); the others (driveline, ratings, frequency
#: grid) follow the paint with the rest (docs/performance.md: 21 fewer models to build first).
FIRST_PAINT_CARDS = 3


def create_app() -> pn.template.BaseTemplate:
    """One session's page: the template with the explorer, state from the URL query."""
    # The page font is global; the explorer's own classes are given only to the panes that
    # use them (raw_css would be copied into the shadow root of every one of ~200 components,
    # and the browser matches it in each on every style pass). No browser info (time zone,
    # dark mode, WebGL) is asked for: nothing uses it, and its probe of WebGL took 39 ms of
    # the browser's first-page build (docs/performance.md).
    pn.extension(global_css=[theme.PAGE_CSS], notifications=False, browser_info=False)
    query = dict(pn.state.session_args) if pn.state.curdoc is not None else {}
    bokehjs.install_stylesheet_fix(pn.state.curdoc)
    inputs = Design.input_parameters().values()
    bokehjs.install_accessibility(  # (the sliders name themselves: app.ui.slider)
        pn.state.curdoc, helps={label(p): description(p) for p in inputs},
        file_label=NAMED_FILE_LABEL)
    install_upload_guard(pn.state.curdoc, NAMED_MAX_FILE_BYTES, "named-designs file")
    install_lost_server_notice(pn.state.curdoc)
    doc = pn.state.curdoc
    live = doc is not None and doc.session_context is not None
    explorer = build_explorer(query, defer=live)

    # Bootstrap: no web fonts to fetch (the Fast and Vanilla designs load Google fonts). The
    # sidebar is one root, not one per item: each root makes Bokeh walk the whole model graph
    # again, and 22 roots cost ~0.3 s more per session than 7.
    template = pn.template.BootstrapTemplate(
        title=TITLE, sidebar=[pn.Column(*explorer.sidebar(), sizing_mode="stretch_width",
                                        margin=0)],
        main=explorer.main(), sidebar_width=330,
        meta_viewport="width=device-width, initial-scale=1",
        header_background=theme.BLUE, busy_indicator=None)
    template.explorer = explorer  # for tests and snapshots
    # What is below the fold follows the first paint, which the page reports (it would
    # compete with it in the browser; sent at Panel's onload, it came before the paint in 7
    # of 8 pages here); at once where there is no session.
    if not live:
        explorer.show_rest()
    else:
        explorer.viewport.param.watch(lambda event: explorer.show_rest(), "painted")
    return template


def attach(template, doc) -> None:
    """Attach ``template`` to ``doc`` (Panel's public ``server_doc``) with Bokeh's model graph
    frozen (``Document.models.freeze``): each root the template adds otherwise makes Bokeh
    walk all the page's models again (7 walks; 0.30-0.45 → 0.24 s of a build here; 16 walks
    and 1.4 → 0.8 s when the sliders had jslinks)."""
    with doc.models.freeze():
        template.server_doc(doc, title=TITLE)


def build_explorer(query: dict | None = None, defer: bool = False) -> Explorer:
    """The explorer of a link's ``query``; the default design if the link breaks it
    (``defer``: :class:`Explorer`'s)."""
    try:
        return Explorer(query=query, defer=defer)
    except Exception:  # never a traceback in the page: the default design, and why
        log.exception("the link %r could not be applied; serving the default design", query)
        explorer = Explorer(defer=defer)
        first = next(iter(explorer.controls.widgets))
        explorer.state.errors = {first: "The link could not be applied; showing the default "
                                        "design."}
        explorer.controls.show_errors(explorer.state.errors)
        return explorer


if pn.state.served:  # `panel serve app/ui/explorer.py`: Panel's own server, without vibring's
    _template = create_app()  # runtime (app.serve.server wires the sessions for `vibring serve`)
    _template.servable(title=TITLE)
