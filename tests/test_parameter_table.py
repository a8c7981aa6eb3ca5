"""One parameter table: controls, CLI options, link keys, export inputs and tooltips all come
from the declaration on Design; a new parameter is one declaration."""

import html
import re
from pathlib import Path

import numpy as np
import pytest

from app.cli import build_parser, main
from app.ui.controls import Controls, description, label, number_format
from vibring_core.links import design_query, link_keys, parse_query
from vibring_core import Design, compute_spectra
from vibring_core.design import DRIVELINE, Quantity, Spec, check_value, is_choice

ROOT = Path(__file__).resolve().parent.parent


class ExtendedDesign(Design):
    """A design with one more input, declared once (e.g. a future housing stiffness)."""

    housing_stiffness = Quantity(
        5e7, bounds=(0.0, 1e12), inclusive_bounds=(False, True), softbounds=(1e7, 1e9),
        step=1e6, label="housing stiffness",
        doc="Stiffness of the bearing housing k_h [N/m] (Table 8).",
        spec=Spec("k_h", "N/m", "Table 8", DRIVELINE, key="k_h", always_in_link=False))


def test_an_extra_parameter_gets_a_control_a_cli_flag_and_a_link_key():
    design = ExtendedDesign()
    controls = Controls(design, on_change=lambda changes: None)
    widget = controls.widgets["housing_stiffness"]
    assert widget.label == "k_h, housing stiffness [N/µm]"
    assert (widget.start, widget.end, widget.step, widget.value) == (10.0, 1000.0, 1.0, 50.0)
    assert any("housing_stiffness" in str(card.objects) or widget in card.select(type(widget))
               for card in controls.cards if card.title == DRIVELINE)
    # The command line: a flag named after the key, its doc and range in the help.
    parser = build_parser(ExtendedDesign)
    spectra_parser = parser._subparsers._group_actions[0].choices["spectra"]
    help_text = spectra_parser.format_help()
    assert "--k-h" in help_text and "Table 8" in help_text
    args = parser.parse_args(["spectra", "--k-h", "3e7"])
    assert args.housing_stiffness == 3e7
    # Links: the key reads and writes, and only when not the default.
    assert link_keys(ExtendedDesign)["k_h"] == "housing_stiffness"
    values, errors = parse_query({"k_h": [b"2e8"]}, ExtendedDesign)
    assert values == {"housing_stiffness": 2e8} and errors == {}
    assert "k_h" not in design_query(design)
    assert design_query(ExtendedDesign(housing_stiffness=2e8))["k_h"] == 2e8
    # Validation and the export inputs.
    with pytest.raises(ValueError, match=r"^housing_stiffness must be in \(0, 1e\+12\]; got -1$"):
        ExtendedDesign(housing_stiffness=-1.0)
    assert compute_spectra(design).inputs["housing_stiffness"] == 5e7
    assert Design.input_parameters().keys() < ExtendedDesign.input_parameters().keys()


def test_an_extra_parameter_is_an_error_line_on_the_command_line(capsys):
    assert main(["spectra", "--k-h", "-5"], design_class=ExtendedDesign) == 2
    err = capsys.readouterr().err
    assert err.strip() == "vibring: error: housing_stiffness must be in (0, 1e+12]; got -5"


@pytest.mark.parametrize("name", list(Design.input_parameters()))
def test_every_description_reads_the_same_as_plain_text(name):
    """The controls' help goes to the browser as plain text (``app.ui.controls.tooltip``), not
    as Panel's rendered Markdown: a description must not rely on Markdown (``*``, ``_``,
    backticks, links), so that both show the same words."""
    from panel.pane.markup import Markdown

    text = description(Design.param[name])
    parser = Markdown._get_parser("markdown-it", (), Markdown.hard_line_break)
    assert parser.render(text).strip() == f"<p>{html.escape(text, quote=False)}</p>"


@pytest.mark.slow
@pytest.mark.parametrize("name", list(Design.input_parameters()))
def test_every_control_derives_from_the_declaration(name):
    p = Design.param[name]
    controls = Controls(Design(), on_change=lambda changes: None)
    w = controls.widgets[name]
    assert w.label == label(p) and p.label in w.label.lower()
    assert p.spec.symbol in w.label or p.spec.control == "select"
    # the doc in the control's own unit (issue 28 #6: "[F]" beside a µF range)
    doc = p.doc.replace(f"[{p.spec.unit}]", f"[{p.spec.display_unit}]")
    assert p.spec.reference in description(p) and doc in description(p)
    if p.spec.control == "select":
        assert list(w.options) == list(p.objects) and w.value == p.default
    if p.spec.control == "slider":
        factor = p.spec.display_factor
        assert (w.start, w.end) == pytest.approx((p.softbounds[0] / factor,
                                                  p.softbounds[1] / factor))
        assert w.step == pytest.approx(p.step / factor)
        assert w.format == number_format(p.step / factor)


@pytest.mark.parametrize("step,fmt", [(1.0, "0.[0000]"), (10.0, "0.[0000]"),
                                      (0.5, "0.0[0000]"), (0.01, "0.00[0000]"),
                                      (0.001, "0.000[0000]"), (0.0001, "0.0000[0000]")])
def test_number_format_has_the_decimals_of_the_step(step, fmt):
    assert number_format(step) == fmt


@pytest.mark.parametrize("control", ["knob", ""])
def test_spec_rejects_an_unknown_control(control):
    with pytest.raises(ValueError, match=rf"^control must be 'slider', 'box' or 'select'; got '{control}'$"):
        Spec("x", "-", "ref", DRIVELINE, control=control)


def test_check_value_branches():
    kappa, points = Design.param["kappa"], Design.param["points"]
    with pytest.raises(ValueError, match=r"^kappa must be a number in \[0\.001, 0\.999\]; got None$"):
        check_value(kappa, None)
    with pytest.raises(ValueError, match=r"^points must be an integer in \[2, 100000\]; got "
                                         r"2\.5$"):
        check_value(points, 2.5)
    assert check_value(Design.param["capacitance"], None) is None


def controls_table() -> str:
    """The controls table of docs/explorer.md, derived from the declaration."""
    from app.ui.controls import controls_markdown

    return controls_markdown()


def test_the_explorer_pages_controls_table_is_the_derived_one():
    readme = (ROOT / "docs" / "explorer.md").read_text()
    table = controls_table()
    assert table in readme, "regenerate with: python -c 'from app.ui.controls import " \
                            "controls_markdown; print(controls_markdown())'"
    assert re.search(r"\| κ, stack coupling factor \| - \| \[0\.001, 0\.999\] \| 0.05 – 0.99 \|", table)


def test_each_inputs_roles_are_in_its_declaration_and_the_app_and_core_agree():
    """Issue 26 #5: the tolerance and spread inputs, the default tolerances and the
    optimiser's free inputs are fields of each input's Spec, not side tables."""
    from app.ui.find_best import DEFAULT_FREE
    from vibring_core.local_sensitivity import DEFAULT_TOLERANCES
    from app.ui.tolerances import INPUTS, SYMBOLS
    from vibring_core.tolerancing import SPREAD_PARAMETERS

    specs = {n: p.spec for n, p in Design.input_parameters().items()}
    assert SPREAD_PARAMETERS == Design.spread_inputs()
    assert set(INPUTS) == set(SPREAD_PARAMETERS)  # the card offers what the core spreads
    streams = [specs[n].spread_stream for n in SPREAD_PARAMETERS]
    assert streams == sorted(set(streams))  # one stream each, in order
    assert SYMBOLS["alpha"] == "α (k_cage)" and SYMBOLS["kappa"] == "κ"
    assert DEFAULT_TOLERANCES == {n: s.tolerance for n, s in specs.items() if s.tolerance}
    assert "f_in" not in DEFAULT_TOLERANCES  # FT is a ratio of forces
    assert DEFAULT_FREE == Design.optimiser_free() == ("kappa", "alpha", "beta")
    parser = build_parser()
    assert parser.parse_args(["optimise"]).free == "kappa,alpha,beta"


def test_a_subclass_input_declares_its_roles_too():
    class Freed(Design):
        gap = Quantity(0.5, bounds=(0.0, 1.0), label="gap", doc="A gap [-].",
                       spec=Spec("g", "-", "none", DRIVELINE, tolerance=(0.1, "absolute"),
                                 optimiser_frees=True))

    assert Freed.optimiser_free() == ("kappa", "alpha", "beta", "gap")
    assert Freed.default_tolerances()["gap"] == (0.1, "absolute")
    assert Design.optimiser_free() == ("kappa", "alpha", "beta")  # the base is untouched


@pytest.mark.parametrize("tolerance", [(0.0, "relative"), (0.1, "percent"), (float("nan"),
                                                                              "absolute")])
def test_a_bad_tolerance_in_a_declaration_is_refused(tolerance):
    with pytest.raises(ValueError, match=r"tolerance must be \(width > 0, 'relative' or "
                                         r"'absolute'\); got"):
        Spec("g", "-", "none", DRIVELINE, tolerance=tolerance)


def test_the_map_axes_and_their_ranges_are_in_the_declarations():
    """Issue 26 #5: an input is a map axis as a slider or by declaring ``Spec.map_range``,
    and its default span is that range, else its slider's (no name-by-name special case)."""
    from app.ui.map_settings import AXES, MapSettings, default_range

    params = Design.input_parameters()
    assert set(AXES) == {n for n, p in params.items() if not is_choice(p) and (
        p.spec.control == "slider" or p.spec.map_range is not None)}
    assert "capacitance" in AXES and params["capacitance"].spec.control == "box"
    assert default_range("capacitance") == params["capacitance"].spec.map_range == (1e-7, 5e-6)
    for name in AXES:
        low, high = default_range(name)
        bound_lo, bound_hi = params[name].bounds
        assert bound_lo <= low < high <= bound_hi, name
        if params[name].spec.map_range is None:
            assert (low, high) == tuple(params[name].softbounds)
    settings = MapSettings()
    assert settings.change(y="capacitance") == {}  # as the card's axis menu does
    assert tuple(settings.y_range) == (1e-7, 5e-6)
    assert settings.query() == {"map_y": "capacitance"}  # the default span: not in the link


@pytest.mark.parametrize("span", [(5e-6, 1e-7), (1e-7, float("inf")), (1e-6, 1e-6)])
def test_a_bad_map_range_in_a_declaration_is_refused(span):
    with pytest.raises(ValueError, match=r"map_range must be \(low, high\) with low < high"):
        Spec("C", "F", "eq 10", DRIVELINE, map_range=span)


def test_the_plots_shade_the_bands_their_specs_declare():
    """Issue 26 #5: which plots shade a tolerance band, and in which unit, is each PlotSpec's
    ``band`` (no plot keys or W → mW in the plots' code)."""
    from app.ui.explorer import Explorer
    from app.ui.series import BANDED, PLOTS
    from vibring_core import tolerance

    assert BANDED == tuple(s.key for s in PLOTS if s.band is not None) == ("ft", "power")
    e = Explorer(query={"capacitance": [b"1.6e-06"]})
    result = tolerance(e.state.design, {"capacitance": ("normal", 0.05)}, n=32, seed=0)
    e.plots.set_bands(result)
    for spec in PLOTS:
        view = e.plots.views[spec.key]
        assert view.band_shown == (spec.band is not None), spec.key
        if view.band_shown:
            low, high = spec.shown(spec.band(result))  # SI, shown in engineering units
            np.testing.assert_allclose(view.band_source.data["lo"], low, rtol=1e-6)
            np.testing.assert_allclose(view.band_source.data["hi"], high, rtol=1e-6)
    np.testing.assert_allclose(e.plots.views["power"].band_source.data["hi"],
                               result.power_mean_bands[-1] * 1e3, rtol=1e-6)  # mW shown
    e.plots.set_bands(None)
    assert not any(v.band_shown for v in e.plots.views.values())
