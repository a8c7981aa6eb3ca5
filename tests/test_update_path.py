"""The fast update path: what each fix promises, checked without a browser."""

import gc
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bokeh.document import Document
from app.patches import bokehjs
from app.patches import panel as panel_patches
from app.serve import memory
from app.ui import series
from app.ui.explorer import Explorer
from app.patches.panel import DEBOUNCE_MS
from app.ui.widgets import LiveHTML
from app.ui.plot_view import OVERLAYS, legend_html

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def explorer():
    return Explorer()


# -- y ranges set from the data ------------------------------------------------------------------
def test_axis_range_pads_five_percent_of_the_span():
    assert series.axis_range([np.array([0.0, 10.0]), np.array([2.0, 4.0])]) == pytest.approx(
        (-0.5, 10.5))


def test_axis_range_pads_in_decades_on_a_log_axis():
    lo, hi = series.axis_range([np.array([1e-3, 1.0, 0.0, -1.0])], log=True)
    assert (np.log10(lo), np.log10(hi)) == pytest.approx((-3.15, 0.15)), "non-positive dropped"


def test_axis_range_skips_gaps_and_empty_columns():
    assert series.axis_range([np.array([np.nan, 1.0, 3.0]), np.zeros(0)]) == pytest.approx(
        (0.9, 3.1))
    assert series.axis_range([np.array([np.nan, np.inf])]) is None
    assert series.axis_range([]) is None


def test_axis_range_gives_a_flat_line_room():
    lo, hi = series.axis_range([np.full(5, 2.0)])
    assert lo < 2.0 < hi
    lo, hi = series.axis_range([np.zeros(5)])
    assert lo < 0.0 < hi


def test_y_ranges_follow_the_shown_lines(explorer):
    for key, fig in explorer.plots.figures.items():
        shown = explorer.plots.views[key].shown_columns()
        lo = min(float(np.nanmin(c)) for c in shown)
        hi = max(float(np.nanmax(c)) for c in shown)
        assert fig.y_range.start < lo and hi < fig.y_range.end, key
        assert (fig.y_range.reset_start, fig.y_range.reset_end) == (fig.y_range.start,
                                                                    fig.y_range.end)


def test_a_zoomed_y_axis_is_kept_and_reset_brings_fitting_back(explorer):
    y = explorer.plots.figures["loss"].y_range
    data = explorer.plots.sources["loss"].data
    y.update(start=0.1, end=0.2)  # as a wheel zoom in the browser would
    explorer.controls.widgets["kappa"].value = 0.9
    assert (y.start, y.end) == (0.1, 0.2), "the user's zoom stays while sliders move"
    assert (y.reset_start, y.reset_end) == pytest.approx(
        series.axis_range([data["y"], data["stack"]])), "the reset target follows the data"
    y.update(start=y.reset_start, end=y.reset_end)  # the reset tool
    for kappa in (0.5, 0.2):  # fitting is back on: the ring loss factor falls ~15×
        explorer.controls.widgets["kappa"].value = kappa
    assert (y.start, y.end) == pytest.approx(series.axis_range([data["y"], data["stack"]]))
    assert y.end < 0.1


def test_y_range_includes_overlays_only_while_shown(explorer):
    explorer.load_preset("case1")  # the κ = 0.9 overlay's ring loss factor reaches 0.75
    y = explorer.plots.figures["loss"].y_range
    assert y.end > 0.75
    explorer.load_preset("reset")  # alone again, the design's reaches 0.34: refitted
    assert y.end < 0.4


def test_small_steps_keep_the_axes_still_and_large_ones_refit(explorer):
    ranges = {k: (f.y_range.start, f.y_range.end) for k, f in explorer.plots.figures.items()}
    explorer.controls.widgets["kappa"].value = 0.71
    kept = [k for k, f in explorer.plots.figures.items()
            if (f.y_range.start, f.y_range.end) == ranges[k]]
    assert len(kept) >= 3, "a 0.01 step of κ moves few axes"
    explorer.controls.widgets["kappa"].value = 0.2  # the loss factor peak falls ~15×
    y = explorer.plots.figures["loss"].y_range
    data = explorer.plots.sources["loss"].data
    assert (y.start, y.end) == pytest.approx(series.axis_range([data["y"], data["stack"]]))


# -- one legend for the five plots ---------------------------------------------------------------
def test_legend_lists_design_secondaries_and_shown_overlays():
    text = legend_html({"p0": "κ = 0.5", "ref": "pinned <old>"})
    assert "this design (ring)" in text and "no ring (a, b)" in text and "stack (c, e)" in text
    assert "κ = 0.5" in text and "pinned &lt;old&gt;" in text, "labels are escaped"
    assert 'stroke-dasharray="6 4"' in text, "the pinned line is dashed, as plotted"


def test_plots_have_no_bokeh_legends(explorer):
    for fig in explorer.plots.figures.values():
        assert not fig.legend, "BokehJS measures legend boxes on every paint"


def test_overlays_join_a_plot_when_first_shown_and_stay_hidden_after(explorer):
    """An overlay's line is built and attached the first time it is shown, then shown and
    hidden by ``visible``: a change of a figure's renderers makes BokehJS lay the whole page
    out again (benchmarks/overlays.py: first pin 1.36 → 0.97 s, clearing it 0.93 → 0.22 s
    in Chromium), while a hidden line costs the κ key nothing measurable."""
    from app.ui.plot_view import REFERENCE

    for key, fig in explorer.plots.figures.items():
        view = explorer.plots.views[key]
        assert fig.renderers == [*([view.band_renderer] if view.band_renderer else []),
                                 *view.base_renderers]  # the design's lines (hidden band)
        assert len(view.base_renderers) <= 2 and not view.overlay_renderers
    explorer.load_preset("case2")
    for key, fig in explorer.plots.figures.items():
        view = explorer.plots.views[key]
        assert all(view.overlay_renderers[name] in fig.renderers for name in OVERLAYS)
    explorer.pin()
    attached = {k: list(f.renderers) for k, f in explorer.plots.figures.items()}
    assert all(explorer.plots.views[k].overlay_renderers[REFERENCE].visible for k in attached)
    explorer.unpin()
    assert {k: list(f.renderers) for k, f in explorer.plots.figures.items()} == attached
    assert not any(explorer.plots.views[k].overlay_renderers[REFERENCE].visible
                   for k in attached)
    explorer.pin()
    assert {k: list(f.renderers) for k, f in explorer.plots.figures.items()} == attached


# -- summary panes send only their text ----------------------------------------------------------
def test_live_html_sends_the_same_text_as_panel_html():
    import panel as pn

    text = "<b>Peak FT: 1.00 dB</b> & more"
    live, plain = LiveHTML(text), pn.pane.HTML(text)
    live_model, plain_model = live.get_root(Document()), plain.get_root(Document())
    live.object = plain.object = "<b>Peak FT: 2.00 dB</b> <i>&</i>"
    assert live_model.text == plain_model.text
    assert "Peak FT: 2.00 dB" in live_model.text


# -- framework settings --------------------------------------------------------------------------
@pytest.mark.slow
def test_controls_answer_without_panel_debounce(explorer):
    assert DEBOUNCE_MS == 0
    for widget in explorer.controls.widgets.values():
        assert set(panel_patches.debounce_of(widget)) == {0}


def test_bokeh_fix_runs_on_document_ready():
    doc = Document()
    bokehjs.install_stylesheet_fix(doc)
    (callback,) = doc.callbacks.js_event_callbacks["document_ready"]
    assert bokehjs.MARKER in callback.code and "InlineStyleSheet" in callback.code
    bokehjs.install_stylesheet_fix(None)  # outside a session: nothing to do, no error


class _RecordingState:
    """What :func:`app.serve.memory.install` registers with Panel's ``pn.state``."""

    def __init__(self, curdoc):
        self.curdoc, self.loads, self.destroys = curdoc, [], []

    def onload(self, callback):
        self.loads.append(callback)

    def on_session_destroyed(self, callback):
        self.destroys.append(callback)


def test_memory_hooks_only_in_a_session(monkeypatch):
    from bokeh.server.contexts import BokehSessionContext

    from app.serve import sessions

    for doc in (None, Document()):  # no document, or one outside a server: nothing
        state = _RecordingState(doc)
        memory.install(state)
        assert state.loads == [] and state.destroys == []
    doc = Document()
    doc._session_context = lambda: BokehSessionContext("sid", None, doc)
    monkeypatch.setattr(sessions, "expire_when_left", lambda doc: None)
    opened = []
    monkeypatch.setattr(sessions, "opened",
                        lambda session_id=None, loop=None: opened.append((session_id, loop)))
    state = _RecordingState(doc)
    memory.install(state)  # a served session: count it, free it at close
    assert state.loads == [] and len(state.destroys) == 1
    assert opened == [("sid", None)]  # by its id (no server here: no event loop)


def _closes_on_a_loop(monkeypatch, closes: int, wait_s: float) -> list:
    """``closes`` sessions close 10 ms apart on a loop of its own (Playwright may own this
    thread's), which then runs ``wait_s``; the reasons of the collections that loop ran (none
    inside a close: one would be on its thread before the close returned). A test server
    of the same test run collects its own closed sessions on its own loop: not counted."""
    import asyncio

    import concurrent.futures
    import threading

    runs = []
    collect = memory.collect_now
    monkeypatch.setattr(memory, "collect_now", lambda reason="now": (
        runs.append((threading.get_ident(), reason)), collect(reason)))

    async def room_leaves():
        here = threading.get_ident()
        for _ in range(closes):
            memory.collect_closed_session(None)
            assert [r for r in runs if r[0] == here] == []  # deferred, not at the close
            await asyncio.sleep(0.01)
        await asyncio.sleep(wait_s)
        return here

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        here = pool.submit(asyncio.run, room_leaves()).result(timeout=30)
    gc.unfreeze()
    return [reason for thread, reason in runs if thread == here]


@pytest.mark.slow
def test_closes_in_a_burst_are_one_collection_on_the_loop(monkeypatch):
    """A room leaving: three sessions close, none is left open; one collection follows, on the
    server's loop, not inside any of the closes."""
    from app.serve import sessions

    monkeypatch.setattr(memory, "CHECK_PERIOD_S", 0.05)
    monkeypatch.setattr(sessions, "open_sessions", lambda: 0)
    assert _closes_on_a_loop(monkeypatch, 3, 0.3) == ["no session open"]


@pytest.mark.slow
def test_a_busy_room_is_not_paused_at_every_close(monkeypatch):
    """Sessions open and the server never idle: closed sessions wait (no pause for anyone)
    until :data:`~app.serve.memory.MAX_PENDING` of them have closed, then one collection."""
    from app.serve import sessions

    monkeypatch.setattr(memory, "CHECK_PERIOD_S", 0.02)
    monkeypatch.setattr(memory, "IDLE_CORES", -1.0)  # never a lull
    monkeypatch.setattr(memory, "MAX_PENDING", 4)
    monkeypatch.setattr(sessions, "open_sessions", lambda: 5)
    assert _closes_on_a_loop(monkeypatch, 3, 0.2) == []
    assert memory._collect["pending"] == 3  # still waiting, held
    memory._collect.update(handle=None, loop=None, first=None, pending=0, cpu=None)
    assert _closes_on_a_loop(monkeypatch, 4, 0.2) == ["4 closed sessions waiting"]


@pytest.mark.parametrize(("open_sessions", "cores", "pending", "waited", "reason"), [
    (3, 0.5, 0, 100.0, None),  # nothing closed: nothing to do
    (0, 0.9, 1, 0.0, "no session open"),  # a room has left: nobody to pause
    (3, 0.05, 1, 0.0, "a lull"),  # sessions open, nobody working
    (3, None, 1, 0.0, None),  # no CPU figure yet
    (3, 0.5, 3, 59.0, None),  # busy: wait
    (3, 0.5, 4, 1.0, "4 closed sessions waiting"),  # memory bound
    (3, 0.5, 2, 60.0, "waited 60 s"),  # time bound
])
def test_why_collect_follows_the_policy(open_sessions, cores, pending, waited, reason):
    assert memory.MAX_PENDING == 4 and memory.MAX_WAIT_S == 60.0 and memory.IDLE_CORES == 0.1
    assert memory.why_collect(open_sessions, cores, pending, waited) == reason


@pytest.mark.parametrize(("cores", "pending", "since_full", "reason"), [
    (0.05, 0, None, None),  # Python runs the full collections: nothing of the server's own
    (0.05, 0, 30.0, None),  # a lull, but the last collection was recent
    (0.05, 0, 61.0, "the old generation, in a lull"),
    (0.5, 0, 61.0, None),  # busy: it waits
    (None, 0, 61.0, None),  # no CPU figure yet
    (0.5, 0, 240.0, "the old generation, 240 s since the last"),  # time bound
    (0.5, 4, 5.0, "4 closed sessions waiting"),  # closed sessions: their own rules
])
def test_the_server_s_own_full_collections_follow_the_policy(cores, pending, since_full,
                                                             reason):
    assert memory.FULL_EVERY_S == 60.0
    assert memory.why_collect(3, cores, pending, 1.0, since_full) == reason


@pytest.mark.slow
def test_with_sessions_open_and_none_closing_the_old_generation_is_collected_in_lulls(
        monkeypatch):
    """The server's own full collections (:func:`memory.own_full_collections`): with
    sessions open and nobody leaving, what reached the old generation is still collected, in
    a lull once :data:`~app.serve.memory.FULL_EVERY_S` has passed, and the checks go on."""
    import asyncio
    import concurrent.futures
    import time as clock

    from tornado.ioloop import IOLoop

    from app.serve import sessions

    monkeypatch.setattr(memory, "CHECK_PERIOD_S", 0.02)
    monkeypatch.setattr(memory, "FULL_EVERY_S", 0.1)
    # every check a lull (this process's CPU is the whole test run's: other tests' threads)
    monkeypatch.setattr(memory, "IDLE_CORES", 1e9)
    monkeypatch.setattr(sessions, "open_sessions", lambda: 2)
    monkeypatch.setitem(memory._collect, "owned", True)
    monkeypatch.setitem(memory._collect, "last_full", clock.monotonic())
    runs = []
    collect = memory.collect_now
    monkeypatch.setattr(memory, "collect_now",
                        lambda reason="now": (runs.append(reason), collect(reason)))

    async def room_stays():
        memory.watch(IOLoop.current())
        deadline = clock.monotonic() + 10.0
        while len(runs) < 2 and clock.monotonic() < deadline:
            await asyncio.sleep(0.05)

    try:
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            pool.submit(asyncio.run, room_stays()).result(timeout=30)
    finally:
        memory._collect.update(handle=None, loop=None, first=None, pending=0, cpu=None)
    assert len(runs) >= 2 and set(runs) == {"the old generation, in a lull"}, runs


@pytest.mark.slow
def test_a_collection_leaves_frozen_objects_alone_and_frees_a_closed_session_s_cycles():
    """The objects a server froze as it started stay frozen (never walked again); what a
    closed session left in cycles is freed."""
    import weakref

    class Part:
        pass

    gc.freeze()
    try:
        before = gc.get_freeze_count()
        kept = [[] for _ in range(1000)]  # made after the freeze, alive, not frozen
        part = Part()
        part.me = part  # a cycle: freed by a collection only
        gone = weakref.ref(part)
        del part
        memory.collect_now("a test")
        assert gone() is None
        # Not unfrozen and frozen again (that would freeze ``kept`` too); a frozen object
        # may still die by its reference count (7 in one CI run).
        after = gc.get_freeze_count()
        assert before - 1000 < after <= before and len(kept) == 1000
    finally:
        gc.unfreeze()


def test_own_full_collections_freezes_the_server_and_turns_pythons_full_ones_off():
    """In a process of its own (it changes the interpreter's collector for good)."""
    code = ("import gc; from app.serve import memory; memory.own_full_collections(); "
            "print(gc.get_freeze_count(), gc.get_threshold()[2], memory._collect['owned'])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    frozen, threshold, owned = done.stdout.split()
    assert int(frozen) > 10_000 and int(threshold) == memory.AUTOMATIC_FULL_OFF
    assert owned == "True"


# -- one-way update path ---------------------------------------------------------------------------
def _count_widget_writes(explorer):
    writes = []
    for name, widget in explorer.controls.widgets.items():
        widget.param.watch(lambda event, name=name: writes.append(name), "value")
    return writes


def test_a_slider_move_writes_no_widget_back(explorer):
    writes = _count_widget_writes(explorer)
    explorer.controls.widgets["kappa"].value = 0.83
    assert writes == ["kappa"], "only the user's own change, no echo into any widget"
    assert explorer.state.design.kappa == 0.83


def test_a_scaled_typed_value_is_not_echoed(explorer):
    writes = _count_widget_writes(explorer)
    explorer.controls.widgets["capacitance"].value = "1.6"  # µF: 1.6e-6 F, 1.5999… back
    assert writes == ["capacitance"]
    assert explorer.state.design.capacitance == 1.6e-6


def test_a_rejected_value_is_written_back_once(explorer):
    writes = _count_widget_writes(explorer)
    explorer.controls.widgets["f_min"].value = "20000"
    assert writes == ["f_min", "f_min"], "the user's value, then the state's last good one"
    assert explorer.controls.widgets["f_min"].value == "10"
    assert "f_min must be less than f_max" in explorer.controls.errors["f_min"].object


def test_a_preset_writes_only_the_widgets_it_changed(explorer):
    writes = _count_widget_writes(explorer)
    explorer.load_preset("case1")  # η_b 0.01 → 0; everything else is already the base
    assert writes == ["eta_b"]
    assert explorer.controls.widgets["eta_b"].value == 0.0


def test_an_accepted_edit_clears_an_earlier_message(explorer):
    explorer.controls.widgets["f_min"].value = "20000"
    assert explorer.controls.errors["f_min"].visible
    explorer.controls.widgets["kappa"].value = 0.8
    assert not explorer.controls.errors["f_min"].visible, "no stale message"


def test_a_zoomed_frequency_axis_survives_a_slider_move_and_a_new_band_resets_it(explorer):
    x = explorer.plots.x_range
    x.update(start=212.0, end=3278.0)  # a box zoom in the browser
    explorer.controls.widgets["kappa"].value = 0.8
    assert (x.start, x.end) == (212.0, 3278.0)
    explorer.controls.widgets["f_max"].value = "20000"
    assert (x.start, x.end) == (10.0, 20_000.0)


def test_plot_png_export_has_a_file_name_not_a_prompt(explorer):
    from bokeh.models import SaveTool

    for key, fig in explorer.plots.figures.items():
        (tool,) = fig.select(type=SaveTool)
        assert tool.filename == f"vibring-{key}"


def test_the_loss_factor_labels_do_not_overlap_when_alpha_is_zero(explorer):
    plots = explorer.plots
    assert plots.eta_vr_label.y_offset == plots.eta_max_label.y_offset == -14
    explorer.controls.widgets["alpha"].value = 0.0  # (1−α)η^max = η^max
    assert plots.eta_vr_label.y == plots.eta_max_label.y
    assert plots.eta_vr_label.y_offset != plots.eta_max_label.y_offset
    explorer.controls.widgets["alpha"].value = 0.3
    assert plots.eta_vr_label.y_offset == -14
