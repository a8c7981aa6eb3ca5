"""The sidebar's Export buttons: the spectra (CSV, JSON) and the checks (JSON) as the command
line writes them (SI units), what the plots show (CSV, display units) and the printable
report, each file made when its button is clicked, from the page as it is then."""

from __future__ import annotations

import io

import panel as pn

from vibring_core.export import checks_json, spectra_csv, spectra_json
from vibring_core.local_sensitivity import MODES, sensitivity

from app.ui.report import report_html
from app.ui.series import BANDED, PLOTS_BY_KEY, plotted_csv


class Downloads(pn.viewable.Viewer):
    """One button a file. ``state`` is the page's :class:`~app.ui.state.ExplorerState`;
    ``plots``, ``tolerances`` and ``sensitivity`` the views whose bands, yield line and
    sensitivity mode the plotted data and the report carry as shown."""

    def __init__(self, state, plots, tolerances, sensitivity_panel, **params):
        super().__init__(**params)
        self.state, self.plots = state, plots
        self.tolerances, self.sensitivity = tolerances, sensitivity_panel
        common = dict(sizing_mode="stretch_width", margin=(2, 8), color="light", embed=False)
        self.buttons = [
            pn.widgets.FileDownload(callback=self.spectra_csv, filename="vibring-spectra.csv",
                                    label="Spectra CSV", **common),
            pn.widgets.FileDownload(callback=self.spectra_json,
                                    filename="vibring-spectra.json", label="Spectra JSON",
                                    **common),
            pn.widgets.FileDownload(callback=self.checks_json, filename="vibring-checks.json",
                                    label="Checks JSON", **common),
            pn.widgets.FileDownload(callback=self.plotted_csv, filename="vibring-plotted.csv",
                                    label="Plotted data CSV (display units)", **common),
            pn.widgets.FileDownload(callback=self.report, filename="vibring-report.html",
                                    label="Report (HTML, the design on one page)", **common),
        ]

    def spectra_csv(self) -> io.StringIO:
        return io.StringIO(spectra_csv(self.state.spectra))

    def spectra_json(self) -> io.StringIO:
        return io.StringIO(spectra_json(self.state.spectra, indent=1))

    def checks_json(self) -> io.StringIO:
        return io.StringIO(checks_json(self.state.checks))

    def report(self) -> io.StringIO:
        """The report of what the page shows: with its named designs, its tolerance line
        and its sensitivities in the chart's mode (as built, the report's default, unless
        the page shows re-tuned)."""
        s, t = self.state, self.tolerances
        shown = None
        if s.ring is None and self.sensitivity.mode.value == MODES[1]:
            shown = sensitivity(s.design, self.sensitivity.tolerances, MODES[1])
        return io.StringIO(report_html(
            s.design, s.spectra, s.checks, given_ring=s.ring is not None,
            named=s.named_results(),
            yield_html=t.yield_line.object if t.result is not None else None,
            sensitivity=shown, units=s.unit_system))

    def plotted_csv(self) -> io.StringIO:
        """What the plots show: the design, every overlay drawn (presets, the pinned
        reference, named designs) and the tolerance band where shaded."""
        s = self.state
        overlays = {label: spectra for label, spectra in s.overlays().values()}
        reference = s.reference_spectra()
        if reference is not None:
            overlays["pinned"] = reference
        overlays.update({name: spectra for name, (spectra, _) in s.named_results().items()})
        bands, run = {}, self.plots.bands_of
        for key in BANDED:
            if run is not None and self.plots.views[key].band_shown:
                bands[key] = PLOTS_BY_KEY[key].band(run)
        return io.StringIO(plotted_csv(s.spectra, overlays, bands, s.unit_system))

    def __panel__(self):
        return pn.Column(*self.buttons, sizing_mode="stretch_width", margin=0)
