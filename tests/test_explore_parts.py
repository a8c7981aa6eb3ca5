"""The explorer's design-space parts without a browser: map settings, the map's numbers and
regions, the latest-wins jobs, sensitivities, tolerance and optimiser inputs."""

import numpy as np
import pytest

from app.ui.map_cells import outline, runs
from app.ui.explorer import Explorer
from app.ui.find_best import FindBest, describe
from app.ui.jobs import Job
from app.ui.map_settings import (AXES, METRICS, MapSettings, compute_map, parse_range,
                              resolution, metric_unit)
from app.ui.tolerances import Tolerances
from vibring_core import Design, optimise, sample, sweep
from vibring_core.design_space import FREQUENCY_ERROR
from vibring_core.units import SI


# -- map settings ------------------------------------------------------------------------------
def test_map_defaults_are_kappa_by_alpha_on_peak_ft():
    s = MapSettings()
    assert (s.x, s.y, s.metric) == ("kappa", "alpha", "peak_ft_db")
    assert s.x_range == Design.param["kappa"].softbounds and s.query() == {}
    assert set(METRICS) >= {"peak_ft_db", "ft_reduction_db", FREQUENCY_ERROR,
                            "peak_ring_loss_factor", "peak_power_mean_w",
                            "peak_stack_voltage_v", "verdict"}
    assert {"kappa", "alpha", "beta", "link_angle", "f_nb", "k_b", "eta_b",
            "capacitance"} <= set(AXES)


@pytest.mark.parametrize("text, message", [
    ("0.3", r"map range of kappa must be LOW:HIGH \(e.g. 0.05:0.99\); got '0.3'"),
    ("a:0.9", r"map range of kappa: must be a number; got 'a'"),
    ("0.9:0.3", r"map range of kappa must lie in \[0.001, 0.999\] - with LOW < HIGH; got "
                r"'0.9:0.3'"),
    ("0.3:1.5", r"must lie in \[0.001, 0.999\]"),
    ("nan:0.5", r"must lie in"),
])
def test_a_bad_map_range_is_refused_with_its_range(text, message):
    with pytest.raises(ValueError, match=message):
        parse_range("kappa", text)


def test_map_ranges_are_typed_in_the_pages_units_and_linked_in_si():
    assert parse_range("k_b", "50:200") == (50e6, 200e6)
    assert parse_range("k_b", "5e7:2e8", SI) == (50e6, 200e6)
    assert parse_range("capacitance", "0.1uF:5µF") == (1e-7, 5e-6)  # a unit of its own
    s = MapSettings()
    assert s.change(x="k_b", x_range="50:200") == {}
    assert s.x_range == (50e6, 200e6) and s.query()["map_xr"] == "5e+07:2e+08"
    again = MapSettings()
    assert again.from_query(s.query()) == {} and again.x_range == s.x_range


def test_map_settings_refuse_bad_values_and_keep_the_rest():
    s = MapSettings()
    errors = s.change(x="points", metric="<b>x</b>", y_range="0:0.5")
    assert set(errors) == {"x", "metric"}
    assert "map x axis must be one of" in errors["x"] and "got 'points'" in errors["x"]
    assert "map metric must be one of" in errors["metric"]
    assert (s.x, s.metric, s.y_range) == ("kappa", "peak_ft_db", (0.0, 0.5))
    errors = s.change(y="kappa")
    assert errors == {"y": "the map's x and y axes must differ; got kappa for both"}
    assert s.y == "alpha"


def test_map_settings_round_trip_through_the_link():
    s = MapSettings()
    s.change(x="beta", y="eta_b", metric="verdict", x_range="0.5:0.9")
    query = s.query()
    assert query == {"map_x": "beta", "map_y": "eta_b", "map_metric": "verdict",
                     "map_xr": "0.5:0.9"}
    t = MapSettings()
    assert t.from_query({k: [v.encode()] for k, v in query.items()}) == {}
    assert t.key() == s.key()
    bad = MapSettings().from_query({"map_x": "kappa", "map_y": "kappa"})
    assert bad == {"y": "Link value map_y: the map's x and y axes must differ; got kappa for "
                        "both; kept the default."}


# -- the map's numbers ----------------------------------------------------------------------
def test_the_map_is_the_batched_sweep_transposed_as_an_image():
    design = Design(eta_b=0.02)
    data = compute_map(design, MapSettings(), n=12)
    sw = sweep(design, kappa=np.linspace(0.05, 0.99, 12), alpha=np.linspace(0.0, 0.6, 12))
    np.testing.assert_array_equal(data.values, sw.metrics["peak_ft_db"].T)
    np.testing.assert_array_equal(data.verdict, sw.metrics["verdict"].T)
    assert data.batched and data.note == "12×12 designs"


def test_a_map_is_computed_once_for_every_page_that_shows_it():
    """Pages of one link (a room opening it, a preset, a design come back to) get the same
    map, computed once; the design's own values of the two axes are not part of it (the sweep
    replaces them); another value of any other input is another map; it cannot be changed in
    place (the pages share it); the process keeps the last MAP_CACHE_ITEMS."""
    from app.ui import map_settings

    settings = MapSettings()
    first = compute_map(Design(beta=0.71), settings, n=6)
    assert compute_map(Design(beta=0.71), MapSettings(), n=6) is first
    assert compute_map(Design(beta=0.71, kappa=0.3, alpha=0.5), settings, n=6) is first
    fresh = map_settings._compute_map(Design(beta=0.71), settings, 6)
    np.testing.assert_array_equal(first.values, fresh.values)
    other = compute_map(Design(beta=0.72), settings, n=6)
    assert other is not first and not np.array_equal(other.values, first.values)
    assert compute_map(Design(beta=0.71), settings, n=7) is not first
    with pytest.raises(ValueError, match="read-only"):
        first.values[0, 0] = 0.0
    for i in range(map_settings.MAP_CACHE_ITEMS):
        compute_map(Design(beta=0.5 + 0.001 * i), settings, n=3)
    again = compute_map(Design(beta=0.71), settings, n=6)
    assert again is not first and np.array_equal(again.values, first.values)
    assert len(map_settings._MAPS) == map_settings.MAP_CACHE_ITEMS


def test_map_metrics_in_display_units_and_blank_where_undefined():
    s = MapSettings()
    s.change(metric="peak_power_mean_w")
    power = compute_map(Design(), s, n=4)
    ref = sweep(Design(), kappa=np.linspace(0.05, 0.99, 4), alpha=np.linspace(0, 0.6, 4))
    np.testing.assert_allclose(power.values, ref.metrics["peak_power_mean_w"].T)  # SI
    assert metric_unit("peak_power_mean_w") == ("mW", 1e-3)
    assert metric_unit("peak_power_mean_w", SI) == ("W", 1.0)
    assert metric_unit(FREQUENCY_ERROR) == ("%", 0.01)
    s.change(metric="peak_stack_voltage_v")
    voltage = compute_map(Design(), s, n=4)
    assert np.isnan(voltage.values).all() and "needs the stack capacitance C" in voltage.note


@pytest.mark.slow
def test_other_circuits_map_coarser_and_say_so():
    """Rule and manual circuits on the batched path at 48×48; optimal tuning (a search per
    design) at 8×8, design by design; the caption names the circuit."""
    resonant = Design(capacitance=1.6e-6, shunt="resonant")
    assert resolution(Design()) == 64 and resolution(resonant) == 48
    assert resolution(resonant.copy(shunt_tuning="optimal")) == 8
    data = compute_map(resonant, MapSettings(), n=3)
    assert data.batched and data.note == "3×3 designs (resonant, rule)"
    one = sample(resonant, kappa=[data.x[1]], alpha=[data.y[2]])
    assert data.values[2, 1] == pytest.approx(one.metrics["peak_ft_db"][0], rel=1e-12)
    optimal = compute_map(resonant.copy(shunt_tuning="optimal"), MapSettings(), n=2)
    assert not optimal.batched
    assert optimal.note == "2×2 designs, each tuned (resonant, optimal)"


def test_region_rectangles_and_outline_follow_the_cells():
    mask = np.array([[True, True, False], [False, True, True]])
    xs, ys = np.array([0.0, 1.0, 2.0]), np.array([0.0, 10.0])
    rects = runs(mask, xs, ys)
    assert rects == {"left": [-0.5, 0.5], "right": [1.5, 2.5], "bottom": [-5.0, 5.0],
                     "top": [5.0, 15.0]}
    edges = outline(mask, xs, ys)
    # 4 cells: the boundary of the staircase has 10 cell edges, each one cell long
    assert all(v.size == 10 for v in edges.values())
    lengths = np.hypot(edges["x1"] - edges["x0"], (edges["y1"] - edges["y0"]) / 10.0)
    np.testing.assert_allclose(lengths, 1.0)
    # the left edge of the first cell, and the top edge of the last
    segments = set(zip(edges["x0"], edges["y0"], edges["x1"], edges["y1"]))
    assert (-0.5, -5.0, -0.5, 5.0) in segments and (1.5, 15.0, 2.5, 15.0) in segments
    assert all(v.size == 0 for v in outline(np.zeros((2, 3), dtype=bool), xs, ys).values())


# -- jobs ----------------------------------------------------------------------------------
class _Session:
    """A document stand-in whose next-tick callbacks the test runs by hand."""

    session_context = object()

    def __init__(self):
        self.callbacks = []

    def add_next_tick_callback(self, fn):
        self.callbacks.append(fn)

    def run(self):
        while self.callbacks:
            self.callbacks.pop(0)()


def test_a_fast_job_draws_only_the_newest_request():
    drawn, doc = [], _Session()
    job = Job(lambda key, result: drawn.append(result), lambda key, exc: None)
    job.request("a", lambda: "A", doc=doc)
    job.request("b", lambda: "B", doc=doc)  # before the tick: replaces a
    doc.run()
    assert drawn == ["B"] and job.done_key == "b" and not job.running
    job.request("b", lambda: "again", doc=doc)  # shown already: nothing to do
    doc.run()
    assert drawn == ["B"]


def test_a_slow_job_runs_on_a_worker_and_drops_a_stale_result():
    import threading

    drawn, doc, gate = [], _Session(), threading.Event()
    busy = []
    job = Job(lambda key, result: drawn.append(result), lambda key, exc: None, busy.append)
    job.request("a", lambda: (gate.wait(5), "A")[1], slow=True, doc=doc)
    job.request("b", lambda: "B", slow=True, doc=doc)  # waits for a
    gate.set()
    for _ in range(200):
        doc.run()
        if not job.running:
            break
        threading.Event().wait(0.01)
    assert drawn == ["B"] and busy == [True, False]


def test_a_slow_job_says_where_its_time_went(caplog):
    """Issue 28 #15: each slow piece's wall-clock trace (submitted → started on a worker →
    ran → picked up on the session's thread → drawn), and its timing line at DEBUG."""
    import logging
    import threading
    import time

    drawn, doc = [], _Session()
    job = Job(lambda key, result: (time.sleep(0.02), drawn.append(result)),
              lambda key, exc: None, name="tolerance")
    with caplog.at_level(logging.DEBUG, logger="vibring.jobs"):
        job.request("a", lambda: (time.sleep(0.05), "A")[1], slow=True, doc=doc)
        for _ in range(300):
            doc.run()
            if not job.running:
                break
            threading.Event().wait(0.01)
    assert drawn == ["A"]
    t = job.trace
    order = [t[k] for k in ("submitted", "started", "ran", "picked", "drawn")]
    assert order == sorted(order)
    assert t["ran"] - t["started"] >= 0.05 and t["drawn"] - t["picked"] >= 0.02
    lines = [r.getMessage() for r in caplog.records if r.name == "vibring.jobs"]
    assert len(lines) == 1 and lines[0].startswith("tolerance: waited ")
    assert "for a worker, ran " in lines[0] and "drew in " in lines[0]


def test_a_job_reports_a_value_error_and_forgets_the_key():
    failed = []
    job = Job(lambda key, result: None, lambda key, exc: failed.append(str(exc)))

    def bad():
        raise ValueError("f_min must be less than f_max")

    job.request("k", bad)
    assert failed == ["f_min must be less than f_max"] and job.done_key is None


# -- tolerance and optimiser inputs -------------------------------------------------------------
@pytest.fixture
def tolerances():
    t = Tolerances(on_result=lambda result: None)
    t.widths["capacitance"].value = 5.0
    return t


@pytest.mark.parametrize("widget, value, message", [
    ("width", 150.0, r"spread of capacitance must be in \[0, 100\] %; got 150"),
    ("samples", 5, r"builds must be an integer in \[10, 100000\]; got 5"),
    ("seed", -1, r"seed must be an integer in \[0, 2147483647\]; got -1"),
    ("target", "abc", r"peak-FT target must be a number; got 'abc'"),
    ("target", "inf", r"peak-FT target must be in \[-200, 200\] dB; got 'inf'"),
    ("none", None, r"set at least one spread above 0 "),
])
def test_tolerance_inputs_are_validated(tolerances, widget, value, message):
    if widget == "width":
        tolerances.widths["capacitance"].param.update(end=None)
        tolerances.widths["capacitance"].value = value
    elif widget == "none":
        tolerances.widths["capacitance"].value = 0.0
    elif widget == "target":
        tolerances.target.value = value
    else:
        w = tolerances.samples if widget == "samples" else tolerances.seed
        w.param.update(start=None)
        w.value = value
    with pytest.raises(ValueError, match=message):
        tolerances.read()


def test_tolerance_request_is_the_widgets(tolerances):
    tolerances.kinds["kappa"].value = "uniform"
    tolerances.widths["kappa"].value = 2.0
    tolerances.target.value = " 21.5 "
    r = tolerances.read()
    assert r.spreads == (("kappa", ("uniform", 0.02)), ("capacitance", ("normal", 0.05)))
    assert (r.n, r.seed, r.target_db) == (1000, 0, 21.5)


def test_the_page_can_re_tune_each_unit_and_says_which_it_ran(tolerances):
    """The Tolerances card's re-tune box reaches vibring_core.tolerance(retune=True): the
    resonant rule's C ±5 % scatter goes flat, and the yield line says which circuit."""
    from app.ui.tolerances import run, yield_html

    design = Design(capacitance=1.6e-6, shunt="resonant")
    tolerances.samples.value = 50
    fixed = tolerances.read()
    tolerances.retune.value = True
    units = tolerances.read()
    assert units.retune and not fixed.retune
    spread = [np.ptp(run(design, r).metrics["peak_ft_db"]) for r in (fixed, units)]
    assert spread[1] < 0.01 < spread[0]
    assert "circuit re-tuned per unit" in yield_html(run(design, units), units)
    assert "circuit fixed as built" in yield_html(run(design, fixed), fixed)


def test_the_bold_yield_is_the_one_without_a_warning(tolerances):
    """Issue 28 #3: "Yield: 99.8 %" in bold counted builds that warn, beside a small "(0.0 %
    without a warning)"; the yield the README defines (and the robust search maximises) is
    the one without a warning."""
    from app.ui.tolerances import run, yield_html

    tolerances.samples.value = 50
    request = tolerances.read()
    result = run(Design(capacitance=1.6e-6), request)  # every build warns (realisable_stack)
    assert result.yield_checks == 1.0 and result.yield_sound == 0.0
    line = yield_html(result, request)
    assert '<b id="yield">Yield: 0.0 %</b>' in line
    assert "(100.0 % with warnings allowed)" in line
    si = yield_html(result, request, SI)  # the same run, its shares as fractions
    assert '<b id="yield">Yield: 0.000</b>' in si and "(1.000 with warnings allowed)" in si
    assert "C normal ±0.05" in si


@pytest.mark.parametrize("free, objective, limit, message", [
    ([], "least peak FT", "", r"free inputs: choose at least one"),
    (["kappa"], "most power at a peak-FT limit", "", r"peak-FT limit: give one in dB"),
    (["kappa"], "least peak FT", "x", r"peak-FT limit must be a number; got 'x'"),
    (["kappa"], "least peak FT", "1e9", r"peak-FT limit must be in \[-200, 200\] dB"),
])
def test_optimiser_inputs_are_validated(free, objective, limit, message):
    best = FindBest(on_found=lambda result: None)
    best.free.value, best.objective.value, best.limit.value = free, objective, limit
    with pytest.raises(ValueError, match=message):
        best.read()


@pytest.mark.slow
def test_the_optimum_is_loaded_named_and_described():
    explorer = Explorer()
    explorer.find_best.free.value = ["kappa", "beta"]
    explorer.find_best.run(explorer.state.design)
    result = explorer.find_best.result
    assert result.feasible and list(explorer.state.named) == ["optimum"]
    assert explorer.state.design.kappa == pytest.approx(result.design.kappa, rel=1e-9)
    assert all(c.status in ("pass", "info") for c in explorer.state.checks)
    text = describe(result)
    assert text.startswith("Optimum: Peak FT ") and "designs evaluated" in text
    direct = optimise(Design(), free=("kappa", "beta"))
    assert result.value == pytest.approx(direct.value, abs=1e-9)
    explorer.find_best.run(explorer.state.design)  # again: still one "optimum"
    assert list(explorer.state.named) == ["optimum"]
    assert "optimum" in explorer.design_map.view.others_source.data["label"]


# -- the explorer ---------------------------------------------------------------------------------
def test_a_click_on_the_map_moves_the_design_rounded_and_inside_the_map():
    explorer = Explorer()
    explorer.pick(0.512345678, -0.01)
    assert (explorer.state.design.kappa, explorer.state.design.alpha) == (0.5123, 0.0)
    assert explorer.design_map.view.design_source.data == {"x": [0.5123], "y": [0.0]}


@pytest.mark.slow
def test_the_map_recomputes_for_other_inputs_not_for_its_own_axes():
    explorer = Explorer()
    first = explorer.design_map.view.data
    explorer._apply({"kappa": 0.6})
    assert explorer.design_map.view.data is first  # only the marker moved
    explorer._apply({"beta": 0.9})
    again = explorer.design_map.view.data
    assert again is not first and not np.array_equal(again.values, first.values)


def test_a_link_can_hide_the_map():
    s = MapSettings()
    assert s.from_query({"map": "off"}) == {} and not s.shown and s.query() == {"map": "off"}
    assert MapSettings().from_query({"map": "<b>"}) == {
        "shown": "Link value map must be on or off; got '<b>'; kept the default."}
    explorer = Explorer(query={"map": "off"})
    assert not explorer.design_map.view.layout.visible
    assert explorer.design_map.view.data is None  # nothing computed while hidden


def test_the_tornado_caption_names_the_bars_colours():
    """Issue 28 #10: the caption said "red: input + tol" where the bars are orange."""
    from app.ui import theme
    from app.ui.sensitivity import SensitivityView

    view = SensitivityView()
    low, high = [r for r in view.figure.renderers if hasattr(r.glyph, "right")]
    assert low.glyph.fill_color == theme.BLUE and high.glyph.fill_color == theme.VERMILLION
    assert theme.VERMILLION.upper() == "#D55E00"  # Okabe-Ito's vermillion: an orange
    caption = view.caption.object
    assert "blue: input − tol" in caption and "orange: input + tol" in caption
    assert "red" not in caption and view.figure.xaxis.axis_label == "Δ peak FT [dB]"


def test_the_map_knows_why_each_cell_is_not_sound():
    """Issue 28 #2 / "the map says why": each cell's first failing check, else its first
    warning, for the hover."""
    from vibring_core.design_space import STATUS_PREFIX
    from app.ui.map_settings import WARN_CODE, MapSettings, compute_map, why_codes
    from vibring_core import sweep

    settings = MapSettings()
    data = compute_map(Design(), settings, n=16)
    assert data.why.shape == data.verdict.shape and data.checks
    assert np.all((data.why == -1) == (data.verdict == 0))
    assert np.all((data.why >= WARN_CODE) == (data.verdict == 1))
    assert np.all(((data.why >= 0) & (data.why < WARN_CODE)) == (data.verdict == 2))
    sw = sweep(Design(), **{settings.x: data.x, settings.y: data.y})
    j, i = np.argwhere(data.verdict == 2)[0]
    named = data.checks[data.why[j, i]]
    assert sw.metrics[STATUS_PREFIX + named][i, j] == 2  # that check fails there
    j, i = np.argwhere(data.verdict == 1)[0]
    named = data.checks[data.why[j, i] - WARN_CODE]
    assert sw.metrics[STATUS_PREFIX + named][i, j] == 1
    codes, ids = why_codes({STATUS_PREFIX + "a": np.array([0, 1, 2, 1]),
                            STATUS_PREFIX + "b": np.array([1, 2, 0, 1])}, shape_t=False)
    assert ids == ("a", "b") and codes.tolist() == [WARN_CODE + 1, 1, 0, WARN_CODE]


def test_warning_cells_keep_the_metric_s_colour():
    """Issue 28 #2: warning cells were veiled (a 14.1 dB design read as a pale mauve off
    the colour bar); now they are dotted and edged, over their own colour."""
    from app.ui.design_map import DesignMapView
    from app.ui.map_settings import MapSettings

    view = DesignMapView(MapSettings(), on_pick=lambda x, y: None)
    glyphs = [r.glyph for r in view.figure.renderers]
    assert not any(type(g).__name__ == "ImageRGBA" for g in glyphs)
    quads = [g for g in glyphs if type(g).__name__ == "Quad"]
    assert len(quads) == 2 and all(g.fill_alpha == 0.0 for g in quads)
    assert {g.hatch_pattern for g in quads} == {".", "/"}


@pytest.mark.slow
def test_a_map_being_computed_says_what_is_coming_not_the_last_map_s_circuit():
    """Issue 28 #8: after switching to −C_n the caption still said "(resonant, optimal)" while
    the next map computed, and the progress bar was drawn over the caption. The bar is now in
    the caption, which says which map is coming; the last map's cells are dimmed meanwhile."""
    explorer = Explorer(query={"shunt": [b"resonant"], "shunt_tuning": [b"optimal"],
                               "capacitance": [b"1.6e-06"]})
    view = explorer.design_map.view
    assert "(resonant, optimal)" in view.caption.object
    assert all(type(o).__name__ != "Progress" for o in view.layout.objects)
    explorer._apply({"shunt": "negative_capacitance", "shunt_tuning": "rule"})
    assert view.pending == " for the negative-capacitance shunt (rule)"
    drawn = view.caption.object
    assert "(negative capacitance, rule)" in drawn
    view.set_busy(True)  # what the job does once a worker's map runs past BUSY_AFTER_MS
    busy = view.caption.object
    assert busy.startswith('<progress class="vr-map-progress"')
    assert "Computing the map for the negative-capacitance shunt (rule)…" in busy
    assert "resonant" not in busy and view.image.glyph.global_alpha < 1.0
    view.set_busy(False)  # superseded or failed without a new map: the last caption again
    assert view.caption.object == drawn and view.image.glyph.global_alpha == 1.0


def test_the_map_downloads_as_vibring_sweep_writes_it(tmp_path):
    """Issue 28, "the map out of the page": the shown map's file is what `vibring sweep`
    writes for its two axes around the design, as CSV and as netCDF (CF attributes)."""
    import io

    import xarray as xr

    from app.cli import main

    explorer = Explorer(query={"capacitance": [b"1.6e-06"], "beta": [b"0.82"]})
    dm = explorer.design_map
    s = dm.settings
    n = dm.view.full_resolution
    assert (s.x, s.y, n) == ("kappa", "alpha", 64)
    axes = [f"--{s.x}", f"{s.x_range[0]!r}:{s.x_range[1]!r}:{n}",
            f"--{s.y}", f"{s.y_range[0]!r}:{s.y_range[1]!r}:{n}"]
    target = tmp_path / "cli.csv"
    assert main(["sweep", "--capacitance", "1.6e-06", "--beta", "0.82", *axes,
                 "--output", str(target)]) == 0
    page_csv = dm._map_csv().getvalue()
    assert page_csv == target.read_text(encoding="utf-8")
    assert "# beta = 0.82" in page_csv and page_csv.count("\n") == 64 * 64 + 1 + page_csv.count("#")
    nc = tmp_path / "cli.nc"
    assert main(["sweep", "--capacitance", "1.6e-06", "--beta", "0.82", *axes,
                 "--output", str(nc)]) == 0
    with xr.open_dataset(io.BytesIO(dm._map_netcdf().getvalue()), engine="scipy") as a, \
            xr.open_dataset(nc) as b:
        page, cli = a.load(), b.load()
    xr.testing.assert_identical(page, cli)
    shown = dm.view.data.values  # the map's metric in display units, rows along y
    np.testing.assert_allclose(page["peak_ft_db"].values.T, shown, rtol=1e-6)
    assert page["peak_ft_db"].attrs["units"] == "dB"


def test_the_link_follows_the_design_map_s_settings():
    """A map setting changed in its card (axis, range, metric, shown) reaches the link: the
    explorer watches the settings' parameters (no hook set on the map afterwards)."""
    e = Explorer()
    scheduled = []
    e._schedule_url = lambda: scheduled.append(dict(e.design_map.settings.query()))
    e.design_map.widgets["metric"].value = "verdict"
    e.design_map.widgets["x"].value = "beta"
    e.design_map.widgets["x_range"].value = "oops"  # refused: nothing new for the link
    assert [q.get("map_metric") for q in scheduled] == ["verdict", "verdict"]
    assert scheduled[-1]["map_x"] == "beta"
    e.design_map.widgets["shown"].value = False
    assert len(scheduled) == 3 and scheduled[-1].get("map") == "off"
