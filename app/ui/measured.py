"""The "Measured data" card: load-frame records in, the calibrated ring out.

Records (the CSV contract or TDMS, :mod:`vibring_core.loadframe.records`) are dropped or
chosen in a file dropper that sends them in pieces (:class:`app.ui.dropper.RecordsDropper`: a
record of many MB crosses the websocket under its 1 MB message limit), read and checked on a worker thread, each
problem said beside the card with the file and line; the good records stay. "Fit the ring"
identifies the parts from all of them at once on a worker thread (the page answers
meanwhile), loads the calibrated ring as the ring as built and keeps it as the named design
"calibrated", with the parts' table (±, what the tests could not tell apart) and a plot of
the normalised residuals. The measured points go on plots (c) and (e) (the explorer's).
"""

from __future__ import annotations

import html
import os
import tempfile

import numpy as np
import panel as pn

from vibring_core.loadframe import FREE_PARTS, RecordError, identify
from vibring_core.loadframe.records import check_campaign, parse_bytes
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme
from app.ui.cards import lazy_card
from app.ui.jobs import Job
from app.ui.test_report import COLOURS, parts_table, svg_xy
from app.ui.dropper import RecordsDropper
from app.ui.widgets import HTML, message_line, say

#: The calibrated ring's name among the named designs.
NAME = "calibrated"
#: The most records a campaign takes in the page, and their size (each, all) [bytes]: the
#: dropper refuses more in the browser, and the server again (:class:`RecordsDropper`).
MAX_RECORDS = 12
MAX_RECORD_BYTES = 50 * 1024 * 1024
MAX_CAMPAIGN_BYTES = 100 * 1024 * 1024
CHUNK_BYTES = 512 * 1024
PARTS_CSS = (".vr-parts{border-collapse:collapse;margin:4px 0} .vr-parts td,.vr-parts th"
             "{padding:1px 4px;text-align:right;border-bottom:1px solid #eee}"
             " .vr-parts .l{text-align:left} .vr-parts td[title]{text-decoration:underline "
             "dotted}")


def read_uploads(files: dict) -> tuple[list, list[str]]:
    """``(records, problems)`` of the dropped files (name → bytes or text): every record
    read and checked alone; one problem line per file that is not a record."""
    records, problems = [], []
    for name, data in files.items():
        source = os.path.basename(str(name))[:120] or "record"
        raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        try:
            if len(raw) > MAX_RECORD_BYTES:
                raise RecordError(f"{source}: over the {MAX_RECORD_BYTES // 2 ** 20} MB a "
                                  "record may hold in the page (vibring identify reads up "
                                  "to 500 MB)")
            if source.lower().endswith(".tdms"):
                records.append(_read_tdms_bytes(source, raw))
            else:
                records.append(parse_bytes(source, raw))
        except ValueError as exc:
            problems.append(str(exc))
        except Exception as exc:  # whatever a hostile file does is said, never lost
            problems.append(f"{source}: could not be read ({type(exc).__name__})")
    if records:
        try:
            check_campaign(records)
        except ValueError as exc:
            problems.append(str(exc))
            records = [r for r in records if r.link_angle == records[0].link_angle]
    return records, problems


def _read_tdms_bytes(source: str, raw: bytes):
    from vibring_core.loadframe.tdms import read_tdms

    with tempfile.NamedTemporaryFile(suffix=".tdms") as fh:
        fh.write(raw)
        fh.flush()
        return read_tdms(fh.name, source)


def residual_svg(fit) -> str:
    """The normalised residuals (σ) of every record's dwells against frequency."""
    series = []
    for i, (rec, res) in enumerate(zip(fit.records, fit.residuals)):
        f = [d["frequency_hz"] for d in res["dwells"]]
        colour = COLOURS[i % len(COLOURS)]
        series.append({"x": f, "y": [d["normalised_real"] for d in res["dwells"]],
                       "kind": "points", "colour": colour})
        series.append({"x": f, "y": [d["normalised_imag"] for d in res["dwells"]],
                       "kind": "points", "colour": colour})
    flat = np.concatenate([np.asarray(s["y"], float) for s in series])
    series.append({"x": [min(min(s["x"]) for s in series), max(max(s["x"]) for s in series)],
                   "y": [0.0, 0.0], "colour": "#999", "width": 1.0})
    title = f"residuals, Re and Im [σ]; χ²/dof {fit.chi2_reduced:.3g}"
    svg = svg_xy(title, "frequency f [Hz]", "residual [σ]", series, width=300, height=200)
    big = int(np.sum(np.abs(flat) > 3))
    return svg + (f"<div style='font-size:11px'>{big} of {flat.size} residuals beyond 3σ"
                  "</div>")


def records_html(records) -> str:
    cell = "style='padding:1px 4px'"
    rows = "".join(f"<tr><td style='color:{COLOURS[i % len(COLOURS)]}'>●</td>"
                   f"<td {cell}>{html.escape(r.source)}</td><td {cell}>{html.escape(r.label)}"
                   f"</td><td {cell}>{len(r.dwells)}</td></tr>" for i, r in enumerate(records))
    return ("<table style='font-size:11px;border-collapse:collapse'><tr><th></th><th>file"
            f"</th><th>test</th><th>dwells</th></tr>{rows}</table>")


class MeasuredData(pn.viewable.Viewer):
    """The sidebar card. ``on_records(records)`` shows the points on the plots;
    ``on_fit(fit)`` loads the calibrated ring (the explorer's); ``start()`` gives the first
    guess and the driveline ``(ring, driveline)``."""

    def __init__(self, on_records, on_fit, start, **params):
        super().__init__(**params)
        self._on_records, self._on_fit, self._start = on_records, on_fit, start
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        self.dropper = RecordsDropper(
            most_files=MAX_RECORDS, most_file_bytes=MAX_RECORD_BYTES,
            most_bytes=MAX_CAMPAIGN_BYTES, chunk_bytes=CHUNK_BYTES, accept=".csv,.txt,.tdms",
            label="Load-frame records (CSV or TDMS)", css_classes=["vr-measured-files"], **row)
        self.free = pn.widgets.MultiChoice(label="Parts to identify", value=list(FREE_PARTS),
                                           options=list(FREE_PARTS), **row)
        self.fit_button = pn.widgets.Button(label="Fit the ring to these tests",
                                            color="primary", disabled=True, **row)
        self.progress = pn.indicators.Progress(active=True, value=-1, visible=False, height=6,
                                               sizing_mode="stretch_width", margin=(2, 10))
        self.message = message_line(name="measured_message")
        self.records_view = HTML("", visible=False, margin=(2, 10),
                                         stylesheets=[theme.CSS], sizing_mode="stretch_width",
                                         name="measured_records")
        self.result = HTML("", visible=False, margin=(2, 6),
                                   stylesheets=[theme.CSS, PARTS_CSS],
                                   sizing_mode="stretch_width", name="measured_fit",
                                   styles={"font-size": "11px", "overflow-x": "auto"})
        self.records: list = []
        self.fit = None
        self.read_job = Job(self._read, self._failed, self._busy, name="records read")
        self.fit_job = Job(self._fitted, self._failed, self._busy, name="fit")
        self.dropper.on_files(self.read)
        self.fit_button.on_click(lambda event: self.run_fit())
        self.card = lazy_card("Measured data (load frame)", [
            HTML("Drop load-frame records (CSV as <code>vibring identify</code> "
                         "reads them, or TDMS): one test per file, a ring's cage, blocked, "
                         "short, open and shunted tests.", margin=(0, 10),
                         styles={"font-size": "12px", "color": "#444"}),
            self.dropper, self.message, self.records_view, self.free, self.fit_button,
            self.progress, self.result])

    # -- records -------------------------------------------------------------------------
    def read(self, files: dict) -> None:
        """Read the dropped files on a worker thread (each checked; problems said)."""
        refused = self.dropper.refused or None
        files = dict(files or {})
        key = tuple((k, len(v)) for k, v in files.items())
        self.read_job.request(key, lambda: (*read_uploads(files), refused), slow=True,
                              doc=pn.state.curdoc)

    def _read(self, key, result) -> None:
        records, problems, refused = result
        if refused:
            problems = [refused, *problems]
        self.records = records
        self.fit = None
        self.say("; ".join(problems) if problems else None)
        self.records_view.object = records_html(records) if records else ""
        self.records_view.visible = bool(records)
        self.fit_button.disabled = not records
        self.result.visible = False
        self._on_records(records)

    # -- the fit -------------------------------------------------------------------------
    def run_fit(self) -> None:
        if not self.records:
            self.say("drop at least one record first")
            return
        if not self.free.value:
            self.say("choose at least one part to identify")
            return
        start, line = self._start()
        records, free = list(self.records), list(self.free.value)
        key = (tuple(id(r) for r in records), tuple(free), start, line)
        self.say(None)
        self.fit_job.request(key, lambda: identify(records, free=free, start=start,
                                                   driveline=line),
                             slow=True, doc=pn.state.curdoc)

    #: The unit system the fit's parts are said in (:meth:`set_units`).
    units = ENGINEERING

    def set_units(self, units: UnitSystem) -> None:
        """Say the calibrated ring's parts again in ``units``."""
        if units is self.units:
            return
        self.units = units
        if self.fit is not None and self.result.visible:
            self._describe(self.fit)

    def _fitted(self, key, fit) -> None:
        self.fit = fit
        self._describe(fit)
        self._on_fit(fit)

    def _describe(self, fit) -> None:
        notes = "".join(f"<p style='color:#8a4b00'>{html.escape(n)}</p>" for n in fit.notes)
        circuit = html.escape(fit.circuit_note)
        self.result.object = (f"<b>Calibrated ring</b> (loaded as the ring as built; kept "
                              f"as “{NAME}”; its circuit: {circuit})"
                              f"{parts_table(fit, compact=True, units=self.units)}{notes}"
                              f"{residual_svg(fit)}")
        self.result.visible = True

    # -- messages ------------------------------------------------------------------------
    def say(self, message: str | None) -> None:
        say(self.message, message)

    def _failed(self, key, exc) -> None:
        self.say(str(exc))

    def _busy(self, busy: bool) -> None:
        self.progress.visible = busy
        self.fit_button.disabled = busy or not self.records

    def __panel__(self):
        return self.card


def measured_points(records) -> dict:
    """The ring tests' measured points for plots (c) and (e): per plot, columns ``f``,
    ``y``, ``lo``, ``hi``, ``test``, ``colour`` (SI: η [-], Re k [N/m])."""
    out = {"loss": {k: [] for k in ("f", "y", "lo", "hi", "test", "colour")},
           "stiffness": {k: [] for k in ("f", "y", "lo", "hi", "test", "colour")}}
    for i, rec in enumerate(records):
        if rec.test != "ring":
            continue
        colour = COLOURS[i % len(COLOURS)]
        k, std = rec.stiffness, rec.stiffness_std
        eta = k.imag / k.real
        eta_err = std * np.sqrt(1.0 + eta ** 2) / np.abs(k.real)
        for key, y, err in (("loss", eta, eta_err), ("stiffness", k.real, std)):
            col = out[key]
            col["f"] += list(rec.frequency_hz)
            col["y"] += list(y)
            col["lo"] += list(y - err)
            col["hi"] += list(y + err)
            col["test"] += [f"{rec.source} ({rec.label})"] * len(y)
            col["colour"] += [colour] * len(y)
    return out

