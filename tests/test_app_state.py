"""The explorer without a browser: sources, summary, presets, pinning, last good state."""

import numpy as np
import panel as pn
import pytest

from app.ui.explorer import Explorer
from vibring_core.links import parse_query
from app.ui.plot_view import OVERLAYS
from app.ui.series import PLOTS
from app.ui.state import ExplorerState
from vibring_core import Design, compute_spectra

#: The plots carry float32 (display precision); the model itself is float64.
DISPLAY_RTOL = 1e-6


@pytest.fixture
def explorer():
    return Explorer()


def _snapshot(explorer):
    return {k: {c: np.array(v) for c, v in src.data.items()}
            for k, src in explorer.plots.sources.items()}


@pytest.mark.slow
def test_initial_sources_hold_the_default_design(explorer):
    ref = compute_spectra(Design())
    ft = explorer.plots.sources["ft"].data
    np.testing.assert_allclose(ft["f"], ref.frequency_hz, rtol=DISPLAY_RTOL)
    np.testing.assert_allclose(ft["y"], 20 * np.log10(np.abs(ref.force_transmissibility)),
                               rtol=DISPLAY_RTOL, atol=1e-5)
    np.testing.assert_allclose(explorer.plots.sources["stiffness"].data["y"],
                               ref.ring_stiffness.real / 1e6, rtol=DISPLAY_RTOL)
    assert ft["y"].dtype == np.float32
    assert f"Peak FT: {ref.summary.peak_ft_db:.2f} dB" in explorer.summary.headline.object


@pytest.mark.slow
@pytest.mark.parametrize("name,value", [("kappa", 0.9), ("alpha", 0.35), ("beta", 0.6),
                                        ("link_angle", 30.0), ("f_nb", 1500.0), ("k_b", 3e8),
                                        ("eta_b", 0.05), ("f_in", 40.0)])
def test_every_parameter_updates_every_source_and_the_summary(explorer, name, value):
    before = _snapshot(explorer)
    headline, checks = explorer.summary.headline.object, explorer.summary.checks.object
    explorer.controls.widgets[name].value = explorer.controls.widgets[name].value  # no-op
    from app.ui.controls import to_display

    explorer.controls.widgets[name].value = to_display(Design.param[name], value)
    assert getattr(explorer.state.design, name) == pytest.approx(value)
    after = _snapshot(explorer)
    expected = compute_spectra(Design(**{name: value}))
    np.testing.assert_allclose(after["ft"]["y"],
                               20 * np.log10(np.abs(expected.force_transmissibility)),
                               rtol=DISPLAY_RTOL, atol=1e-5)
    changed = [k for k in after if not np.allclose(after[k]["y"], before[k]["y"], rtol=1e-9)]
    # f_in scales forces and power only; link angle changes the stack, not the driveline;
    # k_b scales every stiffness and the mass together, so FT (a ratio) stays put.
    if name == "k_b":
        assert set(changed) == {"compliance", "power", "stiffness"}
    elif name == "f_in":
        assert changed == ["power"]
    elif name == "link_angle":
        assert changed == [] and not np.allclose(after["stiffness"]["stack"],
                                                 before["stiffness"]["stack"], rtol=1e-9)
    else:
        assert set(changed) >= {"ft", "compliance", "power"}
    if name not in ("link_angle",):
        assert explorer.summary.headline.object != headline or name == "f_in"
    if name in ("kappa", "link_angle", "alpha"):
        assert explorer.summary.checks.object != checks


@pytest.mark.slow
def test_invalid_value_keeps_last_good_state(explorer):
    explorer.controls.widgets["kappa"].value = 0.9
    good = _snapshot(explorer)
    headline = explorer.summary.headline.object
    explorer.controls.widgets["rated_voltage"].value = "0"  # bound: ≥ 1e-3 V
    assert explorer.state.design.rated_voltage == 200.0
    assert explorer.controls.widgets["rated_voltage"].value == "200", "the good value shows"
    err = explorer.controls.errors["rated_voltage"]
    assert err.visible and "rated_voltage must be in [0.001, 100000] V; got 0 V" in err.object
    assert explorer.summary.headline.object == headline
    for k, cols in _snapshot(explorer).items():
        np.testing.assert_array_equal(cols["y"], good[k]["y"])
    explorer.controls.widgets["kappa"].value = 0.8
    assert not explorer.controls.errors["rated_voltage"].visible


@pytest.mark.slow
def test_inconsistent_grid_is_rejected_with_a_message(explorer):
    explorer.controls.widgets["f_min"].value = "20000"
    assert explorer.state.design.f_min == 10.0
    assert "f_min must be less than f_max" in explorer.controls.errors["f_min"].object
    explorer.controls.widgets["points"].value = "501"
    assert len(explorer.plots.sources["ft"].data["f"]) == 501


@pytest.mark.slow
def test_capacitance_shows_resistance_and_voltage(explorer):
    explorer.controls.widgets["capacitance"].value = "1.6"  # µF
    assert explorer.state.design.capacitance == pytest.approx(1.6e-6)
    s = compute_spectra(Design(capacitance=1.6e-6))
    assert f"R_L^max: {s.derived.r_l_ohm:.4g} Ω" in explorer.summary.headline.object
    assert "Peak stack voltage" in explorer.summary.headline.object
    explorer.controls.widgets["capacitance"].value = ""
    assert explorer.state.design.capacitance is None
    assert "R_L^max" not in explorer.summary.headline.object


@pytest.mark.slow
@pytest.mark.parametrize("key,values,label", [
    ("case1", {"kappa": (0.5, 0.7, 0.9)}, "κ = 0.5"),
    ("case2", {"alpha": (0.3, 0.2, 0.1)}, "α = 0.3"),
])
def test_report_presets_overlay_three_designs(explorer, key, values, label):
    explorer.load_preset(key)
    assert explorer.state.design.eta_b == 0.0 and explorer.state.design.kappa == 0.7
    (name, variants), = values.items()
    for overlay, v in zip(OVERLAYS, variants):
        expected = compute_spectra(Design(eta_b=0.0, **{name: v}))
        np.testing.assert_allclose(explorer.plots.sources["loss"].data[overlay],
                                   expected.ring_loss_factor, rtol=DISPLAY_RTOL)
        assert all(r.visible for r in [v.overlay_renderers[overlay] for v in explorer.plots.views.values()])
    assert f"{label}</span>" in explorer.plots.legend.object, "the shared legend names p0"
    # Overlays stay while the sliders move.
    explorer.controls.widgets["kappa"].value = 0.8
    assert all(r.visible for r in [v.overlay_renderers["p1"] for v in explorer.plots.views.values()])
    explorer.load_preset("reset")
    assert explorer.state.design.inputs() == Design().inputs()
    assert not any(r.visible for r in [v.overlay_renderers["p0"] for v in explorer.plots.views.values()])
    assert label not in explorer.plots.legend.object


@pytest.mark.slow
def test_table1_preset(explorer):
    explorer.load_preset("table1")
    assert explorer.state.design.kappa == 0.72


@pytest.mark.slow
def test_pin_reference_then_move(explorer):
    explorer.pin()
    pinned = np.array(explorer.plots.sources["ft"].data["y"])
    explorer.controls.widgets["kappa"].value = 0.9
    np.testing.assert_array_equal(explorer.plots.sources["ft"].data["ref"], pinned)
    assert all(r.visible for r in [v.overlay_renderers["ref"] for v in explorer.plots.views.values()])
    assert not np.array_equal(explorer.plots.sources["ft"].data["y"], pinned)
    explorer.unpin()
    assert not any(r.visible for r in [v.overlay_renderers["ref"] for v in explorer.plots.views.values()])


@pytest.mark.slow
def test_target_frequency_marker_and_eta_levels_follow_the_design(explorer):
    explorer.controls.widgets["beta"].value = 0.6
    assert all(span.location == pytest.approx(600.0) for span in [v.target_span for v in explorer.plots.views.values()])
    s = compute_spectra(Design(beta=0.6))
    assert explorer.plots.eta_vr_span.location == pytest.approx(s.derived.eta_vr_max)
    assert explorer.plots.eta_max_span.visible and explorer.plots.eta_vr_label.visible


@pytest.mark.slow
def test_resistive_only_bounds_are_not_drawn_for_other_circuits():
    e = Explorer(query={"capacitance": [b"1.6e-6"], "shunt": [b"resonant"]})
    items = (e.plots.eta_max_span, e.plots.eta_vr_span, e.plots.eta_max_label,
             e.plots.eta_vr_label)
    assert not any(item.visible for item in items)
    e.controls.widgets["shunt"].value = "resistive"
    assert all(item.visible for item in items)


@pytest.mark.slow
def test_query_round_trip_and_invalid_query():
    values, errors = parse_query({"kappa": [b"0.9"], "alpha": [b"x"], "points": [b"301"],
                                  "unknown": [b"1"]})
    assert values == {"kappa": 0.9, "points": 301}
    assert "alpha: must be a number; got 'x'" in errors["alpha"]
    e = Explorer(query={"kappa": [b"0.9"], "beta": [b"2"]})
    assert e.state.design.kappa == 0.9 and e.state.design.beta == 0.8
    assert "beta must be in [0.01, 0.999]; got 2" in e.controls.errors["beta"].object
    state = ExplorerState(design=Design(kappa=0.9, capacitance=1e-6))
    assert state.query()["kappa"] == 0.9 and state.query()["capacitance"] == 1e-6
    assert set(state.query()) >= {"kappa", "alpha", "beta", "link_angle", "f_nb", "k_b",
                                  "eta_b", "f_in"}


@pytest.mark.slow
def test_sources_never_hold_nan(explorer):
    for key in ("case1", "case2"):
        explorer.load_preset(key)
        explorer.pin()
        for name, src in explorer.plots.sources.items():
            for col, values in src.data.items():
                assert np.all(np.isfinite(values)), (name, col)


@pytest.mark.slow
def test_a_move_sends_only_the_columns_that_changed(explorer):
    explorer.load_preset("case1")
    explorer.pin()
    source = explorer.plots.sources["ft"]
    keep = {c: source.data[c] for c in ("f", "p0", "p1", "p2", "ref", "baseline")}
    explorer.controls.widgets["kappa"].value = 0.8
    for c, array in keep.items():
        assert source.data[c] is array, f"{c} was sent again"
    assert source.data["y"] is not None and not np.array_equal(
        source.data["y"], explorer.plots.sources["ft"].data["ref"])


@pytest.mark.slow
def test_one_source_per_plot_and_figures_are_not_rebuilt(explorer):
    figures = dict(explorer.plots.figures)
    sources = dict(explorer.plots.sources)
    explorer.controls.widgets["kappa"].value = 0.6
    explorer.load_preset("case2")
    assert explorer.plots.figures == figures and explorer.plots.sources == sources
    assert len(sources) == len(PLOTS) == 5


@pytest.mark.slow
def test_importing_the_app_does_not_call_pn_extension():
    import subprocess
    import sys

    code = ("import panel as pn; calls = []; pn.extension = lambda *a, **k: calls.append(1); "
            "import app.ui.explorer, app.ui.plots, app.serve.server, app.cli; print(len(calls))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "0"


@pytest.mark.slow
def test_grid_changes_keep_every_column_with_overlays_and_without(explorer):
    for points in (501, 2001, 501):
        explorer.controls.widgets["points"].value = str(points)
        for src in explorer.plots.sources.values():
            assert {len(v) for v in src.data.values()} == {points}
            assert {"f", "y"} <= set(src.data)
    explorer.load_preset("case2")
    explorer.pin()
    for points in (301, 1001, 301):  # the overlays now drawn follow the grid too
        explorer.controls.widgets["points"].value = str(points)
        for src in explorer.plots.sources.values():
            assert {len(v) for v in src.data.values()} == {points}
            assert {"f", "y", "p1", "ref"} <= set(src.data)
    ref = compute_spectra(Design(kappa=0.7, eta_b=0.0, points=301))
    np.testing.assert_allclose(explorer.plots.sources["loss"].data["p1"], ref.ring_loss_factor,
                               rtol=DISPLAY_RTOL)
    np.testing.assert_allclose(explorer.plots.sources["loss"].data["ref"], ref.ring_loss_factor,
                               rtol=DISPLAY_RTOL)


@pytest.mark.slow
def test_unbounded_baseline_sample_is_a_gap_not_a_number():
    from test_properties import EXACT_RESONANCE

    e = Explorer(state=ExplorerState(design=Design(**EXACT_RESONANCE)))
    data = e.plots.sources["ft"].data
    gap = ~np.isfinite(data["baseline"])
    assert gap.sum() == 1 and np.isnan(data["baseline"][gap]).all()
    assert np.all(np.isfinite(data["y"]))
    assert "unbounded baseline" in e.summary.headline.object
    assert "nan" not in e.summary.headline.object.lower()


@pytest.mark.slow
def test_errors_of_scaled_controls_say_which_unit_the_control_uses(explorer):
    explorer.controls.widgets["capacitance"].value = "0"  # µF
    text = explorer.controls.errors["capacitance"].object
    assert "capacitance must be in [1e-06, 1e+06] µF; got 0 µF" in text
    assert explorer.state.design.capacitance is None
    explorer.controls.widgets["k_b"].value = -50.0  # N/µm, typed beyond the slider
    assert "k_b must be in [1e-06, 1e+07] N/µm; got -50 N/µm" in (
        explorer.controls.errors["k_b"].object)
    assert explorer.controls.widgets["k_b"].value == 100.0, "the last good value shows"
    explorer.controls.widgets["f_min"].value = ""
    assert "f_min needs a value in [0.001, 1e+07] Hz" in (
        explorer.controls.errors["f_min"].object)
    assert explorer.controls.widgets["f_min"].value == "10"


@pytest.mark.slow
def test_a_link_that_breaks_the_build_serves_the_default_design_without_a_traceback(
        monkeypatch):
    """Whatever goes wrong applying a link, the page is the default design with a message."""
    import app.ui.explorer as explorer_module
    import app.ui.page as page_module
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    real = explorer_module.Explorer.__init__

    def failing(self, query=None, **params):
        if query:
            raise ZeroDivisionError("a bug")
        real(self, query=query, **params)

    monkeypatch.setattr(explorer_module.Explorer, "__init__", failing)
    doc = Document()
    with set_curdoc(doc):
        monkeypatch.setattr(type(explorer_module.pn.state), "session_args",
                            property(lambda self: {"kappa": [b"0.9"]}))
        template = page_module.create_app()
    e = template.explorer
    assert e.state.design.inputs() == Design().inputs()
    assert "could not be applied" in e.controls.errors["kappa"].object


@pytest.mark.slow
@pytest.mark.parametrize("name,text,message", [
    ("points", "2.5", "points must be an integer in [2, 100000]; got '2.5'"),
    ("f_max", "0,8", "f_max must be a number in [0.001, 1e+07] Hz; got '0,8'"),
    ("capacitance", "1,6", "capacitance must be a number in [1e-06, 1e+06] µF; got '1,6'"),
    ("rated_voltage", "", "rated_voltage needs a value in [0.001, 100000] V"),
    ("f_min", "<b>10</b>", "f_min must be a number in [0.001, 1e+07] Hz; got '&lt;b&gt;10&lt;/b&gt;'"),
])
def test_number_boxes_answer_every_text(explorer, name, text, message):
    before = explorer.state.design.inputs()
    explorer.controls.widgets[name].value = text
    assert explorer.state.design.inputs() == before
    assert message in explorer.controls.errors[name].object
    from app.ui.controls import box_text

    assert explorer.controls.widgets[name].value == box_text(Design.param[name], before[name])


@pytest.mark.slow
def test_an_emptied_slider_box_asks_for_a_value(explorer):
    explorer.controls.widgets["kappa"].value = None
    assert "kappa needs a value in [0.001, 0.999]" in explorer.controls.errors["kappa"].object
    assert explorer.controls.widgets["kappa"].value == 0.7


@pytest.mark.slow
def test_a_link_with_a_crossed_band_names_the_value_it_rejected():
    """f_min=5000&f_max=100: f_min is applied, f_max is refused with a message about f_max
    (not f_min), and the checks warn that the band misses the resonance."""
    e = Explorer(query={"f_min": [b"5000"], "f_max": [b"100"]})
    assert (e.state.design.f_min, e.state.design.f_max) == (5000.0, 10_000.0)
    text = e.controls.errors["f_max"].object
    assert "Link value ignored, kept the default: f_max must be greater than f_min=5000 Hz" in text
    assert not e.controls.errors["f_min"].visible
    assert 'data-check="frequency_band"' in e.summary.checks.object
    assert "Verdict: sound with warnings" in e.summary.checks.object


@pytest.mark.slow
def test_any_model_exception_rolls_the_state_back_and_the_session_goes_on(explorer,
                                                                          monkeypatch):
    """Whatever the model raises (here a ZeroDivisionError, as κ = 1e-300 once did), the state
    keeps its last good design and results, says why, and the next move works."""
    import app.ui.state as state_module

    real = state_module.compute_spectra

    def fragile(design, *args, **kwargs):
        if design.kappa == 0.42:
            raise ZeroDivisionError("float division by zero")
        return real(design, *args, **kwargs)

    monkeypatch.setattr(state_module, "compute_spectra", fragile)
    good = explorer.state.spectra
    explorer.controls.widgets["kappa"].value = 0.42
    assert explorer.state.design.kappa == 0.7 and explorer.state.spectra is good
    assert "the model cannot evaluate this design (ZeroDivisionError)" in (
        explorer.controls.errors["kappa"].object)
    assert explorer.controls.widgets["kappa"].value == 0.7
    explorer.controls.widgets["alpha"].value = 0.3
    assert explorer.state.design.alpha == 0.3
    assert explorer.state.spectra.inputs["alpha"] == 0.3
    assert not explorer.controls.errors["kappa"].visible


@pytest.mark.slow
def test_the_plotted_data_csv_names_its_design_and_matches_the_plots(explorer):
    explorer.controls.widgets["kappa"].value = 0.9
    text = explorer.export.plotted_csv().getvalue()
    comments = [line for line in text.splitlines() if line.startswith("#")]
    for name, value in explorer.state.design.inputs().items():
        if value is None:  # a value its circuit does not use: not part of the design
            assert not any(c.startswith(f"# {name} =") for c in comments)
        else:
            assert f"# {name} = {value}" in comments  # plain: no Python reprs (issue 28 #13)
    assert "# shunt = resistive" in comments
    header = next(line for line in text.splitlines() if not line.startswith("#")).split(",")
    assert header[:3] == ["frequency [Hz]", "ft design [dB]", "ft no ring [dB]"]
    rows = [line for line in text.splitlines() if not line.startswith("#")][1:]
    table = np.genfromtxt(rows, delimiter=",")
    data = explorer.plots.sources
    np.testing.assert_allclose(table[:, 1], data["ft"].data["y"], rtol=1e-6, atol=1e-5)
    col = header.index("stiffness design [N/µm]")
    np.testing.assert_allclose(table[:, col], data["stiffness"].data["y"], rtol=1e-6)


@pytest.mark.slow
def test_the_plotted_data_csv_holds_the_overlays_it_plots(explorer):
    """Issue 28 #13: the named designs, the pinned reference and the presets drawn on the
    plots are in the file too, under their labels."""
    explorer.pin()
    explorer.controls.widgets["kappa"].value = 0.8
    explorer.save_named("k0.8, stiff")
    text = explorer.export.plotted_csv().getvalue()
    header = next(line for line in text.splitlines() if not line.startswith("#")).split(",")
    assert "ft pinned [dB]" in header and "ft k0.8 stiff [dB]" in header
    rows = [line for line in text.splitlines() if not line.startswith("#")][1:]
    table = np.genfromtxt(rows, delimiter=",")
    pinned = explorer.state.reference_spectra()
    from app.ui.series import PLOTS_BY_KEY

    np.testing.assert_allclose(table[:, header.index("ft pinned [dB]")],
                               PLOTS_BY_KEY["ft"].primary.values(pinned), rtol=1e-6)


@pytest.mark.slow
def test_the_explorer_renders_in_a_notebook_without_a_server():
    """`Explorer` is a Panel object: shown in a notebook cell it renders like any Viewer."""
    import panel as pn
    from bokeh.document import Document

    e = Explorer(query={"kappa": "0.9"})
    doc = Document()
    doc.add_root(pn.panel(e).get_root(doc))
    for name in ("plot_ft", "plot_stiffness", "source_power"):
        assert doc.get_model_by_name(name) is not None, name
    expected = compute_spectra(Design(kappa=0.9)).summary.peak_ft_db
    assert f"Peak FT: {expected:.2f} dB" in e.summary.headline.object


@pytest.mark.slow
def test_a_400_digit_number_box_value_gets_a_message(explorer):
    explorer.controls.widgets["points"].value = "9" * 400
    assert "points must be in [2, 100000]; got an integer of 400 digits" in (
        explorer.controls.errors["points"].object)
    assert explorer.state.design.points == 2001


def test_tick_labels_that_would_touch_are_left_out(explorer):
    """Zoomed inside a decade a log axis labels 2500, 3000, …: they ran together
    ("25003000"); every axis now drops labels that would touch."""
    from bokeh.models import NoOverlap

    for fig in explorer.plots.figures.values():
        for axis in (*fig.xaxis, *fig.yaxis):
            assert isinstance(axis.major_label_policy, NoOverlap)
            assert axis.major_label_policy.min_distance >= 4


@pytest.mark.slow
def test_an_error_line_joins_its_card_below_its_control_when_first_needed(explorer):
    """A page starts without its ~30 empty error lines; the first message puts its line just
    below its control, where it stays (hidden again once the value is good)."""
    controls = explorer.controls
    assert controls.errors == {}, "no error line is made before it has a message"
    controls.widgets["rated_voltage"].value = "0"
    assert list(controls.errors) == ["rated_voltage"]
    card = next(c for c in controls.cards if controls.rows["rated_voltage"] in c.objects)
    at = card.objects.index(controls.rows["rated_voltage"])
    assert card.objects[at + 1] is controls.errors["rated_voltage"]
    assert controls.errors["rated_voltage"].visible
    lines = [o for c in controls.cards for o in c.objects if isinstance(o, pn.pane.HTML)]
    assert lines == [controls.errors["rated_voltage"]]
    controls.widgets["rated_voltage"].value = "150"
    assert card.objects[at + 1] is controls.errors["rated_voltage"]
    assert not controls.errors["rated_voltage"].visible


@pytest.mark.slow
@pytest.mark.parametrize("via", ["control", "link"])
def test_a_message_in_a_collapsed_card_opens_it(via):
    """The ratings card starts collapsed; a message for one of its inputs (typed, or from a
    link) opens it, so the message is seen beside its control, not hidden in a closed card."""
    from vibring_core.design import LIMITS

    name = Design.groups()[LIMITS][0]
    e = Explorer(query={name: "0"} if via == "link" else None)
    card = e.controls.card_of(name)
    assert card.collapsible
    if via == "control":
        assert card.collapsed and not card.objects, "its controls not sent until it opens"
        e.controls.widgets[name].value = "0"
    assert not card.collapsed
    at = card.objects.index(e.controls.rows[name])
    assert card.objects[at + 1] is e.controls.errors[name], "the message under its control"
    assert e.controls.errors[name].visible and name in e.controls.errors[name].object
    # A good value (the rejected one was replaced by the kept one, so another): the message
    # goes, the card stays as it is.
    e.controls.widgets[name].value = str(0.75 * getattr(Design(), name))
    assert not e.controls.errors[name].visible and not card.collapsed


@pytest.mark.slow
def test_a_hidden_controls_error_line_hides_with_it():
    """R's message shows only while R's box does (manual tuning of a resistive shunt)."""
    e = Explorer(query={"shunt_tuning": "manual", "capacitance": "1e-6", "resistance": "1000"})
    assert e.controls.rows["resistance"].visible
    e.controls.widgets["resistance"].value = "-5"
    assert e.controls.errors["resistance"].visible
    e.controls.widgets["shunt_tuning"].value = "rule"
    assert not e.controls.rows["resistance"].visible
    assert not e.controls.errors["resistance"].visible


@pytest.mark.slow
def test_the_page_sends_no_model_it_does_not_use():
    """Two trims of every join (~60 of the page's ~560 models), kept: each help text is a
    plain-text tooltip (no rendered-Markdown HTML model under it), and no renderer carries
    its own nonselection or muted glyph (the page has no selection tool and no Bokeh legend;
    BokehJS derives them if ever needed)."""
    from bokeh.document import Document
    from bokeh.models import GlyphRenderer, Tooltip

    from app.ui.controls import COLLAPSED, description

    doc = Document()
    explorer = Explorer()
    pn.Column(explorer).server_doc(doc)
    # (the collapsed ratings card's controls join the page once it is opened; the ring box
    # and the sensitivity toggle have a help text each too)
    # and the sensitivity toggle have a help text each too; the sliders carry theirs as a
    # property of their own component, and the hand-tuned circuit's boxes join the page when
    # they first show)
    shown = [p for n, p in Design.input_parameters().items() if p.spec.group not in COLLAPSED
             and n not in explorer.controls._absent]
    texts = {description(p) for p in shown if p.spec.control != "slider"}
    texts |= {explorer.ring_entry.text.description, explorer.sensitivity.mode.description}
    assert 0 < len(texts) < len(Design.input_parameters()) + 2
    tooltips = [m for m in doc.models if isinstance(m, Tooltip)]
    assert len(tooltips) == len(texts)
    assert {t.content for t in tooltips} == texts  # plain strings, one per control
    sliders = [m for m in doc.models if "description" in m.properties()
               and "step" in m.properties()]
    assert {m.description for m in sliders} == {description(p) for p in shown
                                                 if p.spec.control == "slider"}
    renderers = [m for m in doc.models if isinstance(m, GlyphRenderer)]
    assert len(renderers) >= 15
    assert all(r.nonselection_glyph == "auto" and r.muted_glyph == "auto" for r in renderers)
    assert all(r.glyph is not None for r in renderers)


def test_a_control_s_help_speaks_its_own_unit():
    """Issue 28 #6: the C tooltip mixed "[F]" with "Valid [1e-06, 1e+06] µF"."""
    from app.ui.controls import description

    for name, p in Design.input_parameters().items():
        spec = getattr(p, "spec", None)
        if spec is None or spec.display_unit == spec.unit:
            continue
        text = description(p)
        assert f"[{spec.unit}]" not in text, (name, text)
        assert spec.display_unit in text, (name, text)
    assert description(Design.param["capacitance"]).startswith(
        "Free stack capacitance C [µF] (eq 10)")
