"""The vibration-ring design explorer: a Panel app over vibring_core.

Its page: :mod:`app.ui.layout` (where its parts sit), :mod:`app.ui.page` (a session's page).
"""

from __future__ import annotations

import html
import urllib.parse
import weakref

import panel as pn
import param

from vibring_core.design import Design
from vibring_core.ring import DESIGN_INPUTS_REPLACED, Ring
from vibring_core.units import UNIT_SYSTEMS, unit_system
from app.ui import theme
from app.ui.controls import Controls
from app.ui.map_settings import MapSettings
from app.ui.figures import frozen, share_stateless
from app.ui.layout import ExplorerLayout
from app.ui.widgets import HTML, LiveHTML, message_line, say
from vibring_core.links import link_text, parse_query, parse_ring_query, query_text
from app.ui.named_card import NamedDesigns
from app.ui.plot_view import NAMED
from app.ui.plots import SpectraPlots
from app.ui.measured import NAME as CALIBRATED
from app.ui.measured import MeasuredData, measured_points
from app.ui.ring_entry import RingEntry, parse_ring_text
from app.ui.state import PRESETS, RING_EDITABLE, ExplorerState, Outcome
from app.ui.find_best import NAME as OPTIMUM
from app.ui.find_best import ROBUST_NAME as ROBUST_OPTIMUM
from app.ui.summary import SummaryPanel, named_table_html
from app.ui.viewport import Viewport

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


class Explorer(ExplorerLayout, pn.viewable.Viewer):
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

