"""The vibration-ring design explorer: a Panel app over vibring_core.

Run with ``vibring serve`` or ``panel serve app/explorer.py``.
"""

from __future__ import annotations

import io
import logging
import urllib.parse

import panel as pn
import param

from vibring_core.export import checks_json, spectra_csv, spectra_json

from app import internals, memory, theme
from app.controls import Controls
from app.links import parse_query, query_text
from app.plots import SpectraPlots
from app.series import plotted_table
from app.state import PRESETS, ExplorerState, Outcome
from app.summary import SummaryPanel

TITLE = "vibring · vibration-ring design explorer"
log = logging.getLogger("vibring.explorer")


class Explorer(pn.viewable.Viewer):
    """Sidebar controls, five plots, headline and checks, presets, pinning and downloads."""

    state = param.ClassSelector(class_=ExplorerState)

    def __init__(self, query: dict | None = None, **params):
        params.setdefault("state", ExplorerState())
        super().__init__(**params)
        self._url_callback = None
        if query:  # a shared link: keep every valid value, explain every rejected one
            values, errors = parse_query(query, type(self.state.design))
            self.state.apply(values)
            self.state.errors = {**{k: f"Link value ignored, kept the default: {msg}"
                                    for k, msg in self.state.errors.items()}, **errors}
        self.summary = SummaryPanel()
        self.plots = SpectraPlots(extra=self.summary.derived)
        self.controls = Controls(self.state.design, self._apply)
        self.controls.show_errors(self.state.errors)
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
        download = dict(sizing_mode="stretch_width", margin=(2, 8), color="light",
                        embed=False)
        self.downloads = [
            pn.widgets.FileDownload(callback=self._csv, filename="vibring-spectra.csv",
                                    label="Spectra CSV", **download),
            pn.widgets.FileDownload(callback=self._spectra_json, filename="vibring-spectra.json",
                                    label="Spectra JSON", **download),
            pn.widgets.FileDownload(callback=self._checks_json, filename="vibring-checks.json",
                                    label="Checks JSON", **download),
            pn.widgets.FileDownload(callback=self._plotted_csv,
                                    filename="vibring-plotted.csv",
                                    label="Plotted data CSV (display units)", **download),
        ]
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
            self.controls.show_values(self.state.design, outcome.touched)
            if outcome.changed:
                self.refresh(update_url=True)

    def pin(self) -> None:
        self.state.pin()
        self.unpin_button.disabled = False
        self.refresh(update_url=False)

    def unpin(self) -> None:
        self.state.unpin()
        self.unpin_button.disabled = True
        self.refresh(update_url=False)

    def refresh(self, update_url: bool = True) -> None:
        """Redraw everything from the state in one batched update (last good state)."""
        s = self.state
        with pn.io.hold():
            self.plots.update(s.spectra, s.overlays(), s.reference_spectra())
            self.summary.update(s.spectra, s.checks)
        if update_url:
            self._schedule_url()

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
        location.search = "?" + urllib.parse.urlencode(query)

    # -- downloads -----------------------------------------------------------------------
    def _csv(self):
        return io.StringIO(spectra_csv(self.state.spectra))

    def _spectra_json(self):
        return io.StringIO(spectra_json(self.state.spectra, indent=1))

    def _checks_json(self):
        return io.StringIO(checks_json(self.state.checks))

    def _plotted_csv(self):
        table = plotted_table(self.state.spectra)
        lines = [",".join(h for h, _ in table)]
        for row in zip(*(values for _, values in table)):
            lines.append(",".join("" if v != v else f"{v:.9g}" for v in row))
        return io.StringIO("\n".join(lines) + "\n")

    # -- layout --------------------------------------------------------------------------
    def sidebar(self) -> list:
        section = dict(margin=(10, 8, 0, 8))
        return [
            *self.controls.cards,
            pn.pane.HTML("<b>Presets</b> (report Figs 37-40)", **section),
            *self._presets.values(),
            pn.pane.HTML("<b>Compare</b>", **section),
            self.pin_button, self.unpin_button,
            pn.pane.HTML("<b>Export</b> (SI units, as the CLI)", **section),
            *self.downloads,
        ]

    def main(self) -> list:
        checks = pn.Column(pn.pane.HTML("<b>Design checks</b>", margin=(4, 10, 0, 10)),
                           self.summary.checks, width=340, margin=(0, 0, 0, 6),
                           styles={"border-left": "1px solid #ddd"})
        return [pn.Column(self.summary.headline,
                          pn.Row(self.plots, checks, sizing_mode="stretch_width"),
                          sizing_mode="stretch_width")]

    def __panel__(self):
        return pn.Row(pn.Column(*self.sidebar(), width=330), *self.main())


def create_app() -> pn.template.BaseTemplate:
    """One session's page: the template with the explorer, state from the URL query."""
    # The page font is global; the explorer's own classes are given only to the panes that
    # use them (raw_css would be copied into the shadow root of every one of ~200 components,
    # and the browser matches it in each on every style pass).
    pn.extension(global_css=[theme.PAGE_CSS], notifications=False)
    query = dict(pn.state.session_args) if pn.state.curdoc is not None else {}
    internals.install_stylesheet_fix(pn.state.curdoc)
    memory.install(pn.state)
    try:
        explorer = Explorer(query=query)
    except Exception:  # never a traceback in the page: the default design, and why
        log.exception("the link %r could not be applied; serving the default design", query)
        explorer = Explorer()
        first = next(iter(explorer.controls.widgets))
        explorer.state.errors = {first: "The link could not be applied; showing the default "
                                        "design."}
        explorer.controls.show_errors(explorer.state.errors)
    # Bootstrap: no web fonts to fetch (the Fast and Vanilla designs load Google fonts). The
    # sidebar is one root, not one per item: each root makes Bokeh walk the whole model graph
    # again, and 22 roots cost ~0.3 s more per session than 7.
    template = pn.template.BootstrapTemplate(
        title=TITLE, sidebar=[pn.Column(*explorer.sidebar(), sizing_mode="stretch_width",
                                        margin=0)],
        main=explorer.main(), sidebar_width=330,
        header_background=theme.BLUE, busy_indicator=None)
    template.explorer = explorer  # for tests and snapshots
    return template


if pn.state.served:
    create_app().servable(title=TITLE)
