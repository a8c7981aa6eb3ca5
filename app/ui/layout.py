"""Where the explorer's parts sit in the page, and when: what the first paint holds (the
first cards of controls, the headline, the first plot and the checks) and what follows it
(:meth:`ExplorerLayout.show_rest`: the parts below the fold, built and put in the page a
step at a time in a live session, :func:`app.ui.steps.run_in_steps`).

:class:`ExplorerLayout` is a part of :class:`app.ui.explorer.Explorer` (its base): it lays
out the parts the explorer makes and acts on.
"""

from __future__ import annotations

import panel as pn

from app.ui import steps
from app.ui.design_map import DesignMap
from app.ui.downloads import Downloads
from app.ui.figures import frozen, share_stateless
from app.ui.find_best import FindBest
from app.ui.front_card import FrontCard
from app.ui.sensitivity import SensitivityPanel
from app.ui.tolerances import Tolerances
from app.ui.widgets import HTML

#: The cards of controls the first paint holds: what a 1600×1000 window shows of the sidebar
#: (the stack and shunt, the circuit, the cage); the others (driveline, ratings, frequency
#: grid) follow the paint with the rest (docs/performance.md: 21 fewer models to build first).
FIRST_PAINT_CARDS = 3

#: The source of every equation, table and figure number on the page.
REPORT_CITATION = ("Model: <i>The Vibration Ring</i>, NASA Seedling Fund Phase 1 Final "
                   "Report; eq, Table and Fig. numbers cite it.")


class ExplorerLayout:
    """The explorer's page layout (a base of :class:`~app.ui.explorer.Explorer`)."""

    def build_rest(self, catch_up: bool = True) -> None:
        """Build the parts below the fold (once): the design map, the sensitivities, the
        Tolerances, Find best and front cards and the exports. A live page builds them after
        its first paint (:meth:`show_rest`, a part at a time): ~1/3 of a page's build on the
        server, and the answer to its first request comes that much sooner."""
        while not self.rest_built:
            self._build_rest_step(catch_up)

    def _build_rest_step(self, catch_up: bool = True) -> None:
        """The next of :meth:`build_rest`'s steps (25-60 ms each here, idle)."""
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
        each step 25-60 ms here, idle, with the server's loop free between them): built in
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
