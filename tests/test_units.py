"""One unit system, chosen (issue 28, "What to build"): the page, its messages, its plotted data
and its report in engineering units or in SI; links, JSON and the spectra CSV always SI."""

import numpy as np
import pytest

from vibring_core import Design, compute_spectra
from vibring_core.units import ENGINEERING, SI, UNIT_SYSTEMS, unit_system

TABLE1_LIKE = {"kappa": [b"0.72"], "capacitance": [b"1.6e-06"], "k_b": [b"8e7"]}


# -- the core ---------------------------------------------------------------------------
def test_each_si_unit_has_one_engineering_unit_and_si_shows_as_held():
    assert ENGINEERING.text(49e6, "N/m") == "49 N/µm"
    assert ENGINEERING.text(1.6e-6, "F") == "1.6 µF" and SI.text(1.6e-6, "F") == "1.6e-06 F"
    assert ENGINEERING.text(0.02797, "H") == "27.97 mH"
    assert ENGINEERING.text(2.5e-4, "W") == "0.25 mW" and SI.text(2.5e-4, "W") == "0.00025 W"
    assert ENGINEERING.text(0.72, "-") == "0.72" == SI.text(0.72, "-")
    assert ENGINEERING.text(None, "F") == "none"
    for si_unit, (shown, size) in ENGINEERING.sizes.items():
        assert SI.unit(si_unit) == si_unit and SI.size(si_unit) == 1.0
        assert ENGINEERING.size(si_unit) == size and shown != si_unit


def test_a_fraction_is_percent_in_engineering_units_and_a_number_in_si():
    assert ENGINEERING.fraction(0.05) == "5 %" and SI.fraction(0.05) == "0.05"
    assert ENGINEERING.fraction(0.998, ".1f") == "99.8 %" and SI.fraction(0.998, ".1f") == "0.998"
    assert ENGINEERING.fraction(0.012, ".1f", signed=True) == "+1.2 %"
    assert SI.fraction(0.012, ".1f", signed=True) == "+0.012"


@pytest.mark.parametrize("text", ["si", " SI ", "Engineering"])
def test_a_unit_system_is_named_in_any_case(text):
    assert unit_system(text) in UNIT_SYSTEMS.values()


@pytest.mark.parametrize("bad", ["cgs", "", None, 3])
def test_an_unknown_unit_system_is_refused_with_the_choices(bad):
    with pytest.raises(ValueError, match=r"^units must be one of engineering, SI; got "):
        unit_system(bad)


def test_an_inputs_display_unit_is_the_engineering_one_of_its_si_unit():
    """One table: the controls' units are not declared input by input (L and P_R were shown
    in H and W beside mH and mW elsewhere)."""
    for name, p in Design.input_parameters().items():
        spec = p.spec
        assert (spec.display_unit, spec.display_factor) == (ENGINEERING.unit(spec.unit),
                                                            ENGINEERING.size(spec.unit)), name
        assert (spec.unit_in(SI), spec.size_in(SI)) == (spec.unit, 1.0)
    assert Design.param["inductance"].spec.display_unit == "mH"


# -- the page ---------------------------------------------------------------------------
@pytest.fixture
def explorer():
    from app.ui.explorer import Explorer

    return Explorer(query=dict(TABLE1_LIKE))


@pytest.mark.slow  # builds an explorer (~1 s)
def test_switching_to_si_restates_every_view_and_computes_nothing(explorer):
    e = explorer
    design, spectra = e.state.design, e.state.spectra
    engineering = {"headline": e.summary.headline.object, "derived": e.summary.derived.object,
                   "checks": e.summary.checks.object}
    k_b = e.controls.widgets["k_b"]
    assert k_b.label == "k_b, bearing stiffness [N/µm]" and k_b.value == 80.0
    e.set_units("SI")
    assert e.state.design is design and e.state.spectra is spectra  # nothing recomputed
    assert e.units_switch.value == "SI"
    # controls: label, span, value and tooltip in N/m, F
    assert k_b.label == "k_b, bearing stiffness [N/m]" and k_b.value == 8e7
    assert (k_b.start, k_b.end) == tuple(Design.param["k_b"].softbounds)
    box = e.controls.widgets["capacitance"]
    assert box.label.endswith("[F]") and box.value == "1.6e-06" and "[F]" in box.description
    # plots: axis labels and data in SI
    views = e.plots.views
    assert views["compliance"].figure.yaxis.axis_label == "|c| [m/N]"
    assert views["stiffness"].figure.yaxis.axis_label == "Re k [N/m]"
    np.testing.assert_allclose(views["stiffness"].source.data["y"],
                               spectra.ring_stiffness.real, rtol=1e-6)
    np.testing.assert_allclose(views["power"].source.data["y"], spectra.power_mean,
                               rtol=1e-6)
    assert "W" in views["power"].hover.tooltips[1][1] and "mW" not in str(
        views["power"].hover.tooltips)
    # the headline and the design numbers
    head, derived = e.summary.headline.object, e.summary.derived.object
    assert "mW" not in head and " W</span>" in head
    assert "N/µm" not in derived and "N/m" in derived and "µF" not in derived
    # the map's axes and the map's range boxes
    e.design_map.settings.change(x="k_b")
    e.design_map.show_settings()
    assert e.design_map.widgets["x_range"].label == "Map x range (LOW:HIGH, N/m)"
    assert e.design_map.widgets["x_range"].value == "1e+07:1e+09" or ":" in (
        e.design_map.widgets["x_range"].value)
    # and back: the page is as it was
    e.set_units("engineering")
    assert k_b.label == "k_b, bearing stiffness [N/µm]" and k_b.value == 80.0
    assert box.value == "1.6"
    assert {"headline": e.summary.headline.object, "derived": e.summary.derived.object,
            "checks": e.summary.checks.object} == engineering


@pytest.mark.slow  # builds an explorer (~1 s)
def test_a_value_typed_in_si_is_taken_in_si(explorer):
    e = explorer
    e.set_units("SI")
    e.controls.widgets["capacitance"].value = "2e-6"
    assert e.state.design.capacitance == 2e-6
    e.controls.widgets["k_b"].value = 9e7
    assert e.state.design.k_b == 9e7
    e.controls.widgets["capacitance"].value = "3"  # 3 F: out of range, said in F
    message = e.controls.errors["capacitance"].object
    assert message.endswith("capacitance must be in [1e-12, 1] F; got 3 F"), message
    assert e.state.design.capacitance == 2e-6


@pytest.mark.slow  # builds an explorer (~1 s)
def test_a_refused_value_is_restated_when_the_units_change(explorer):
    e = explorer
    e.controls.widgets["capacitance"].value = "5000000"  # µF: 5 F, out of range
    assert "µF" in e.controls.errors["capacitance"].object
    e.set_units("SI")
    message = e.controls.errors["capacitance"].object
    assert message.endswith("capacitance must be in [1e-12, 1] F; got 5 F"), message


@pytest.mark.slow  # builds an explorer (~1 s)
def test_the_link_says_si_as_a_view_setting_and_its_values_stay_si(explorer):
    from app.ui.explorer import Explorer

    e = explorer
    before = e.state.query()
    e.set_units("SI")
    assert e.state.query() == before  # the design's values: SI whatever is shown
    query = {k: [str(v).encode()] for k, v in before.items()}
    query["units"] = [b"SI"]
    again = Explorer(query=query)
    assert again.state.units == "SI" and again.units_switch.value == "SI"
    assert again.controls.widgets["k_b"].label.endswith("[N/m]")
    assert again.plots.views["power"].figure.yaxis.axis_label == "P_mean [W]"


@pytest.mark.slow  # builds an explorer (~1 s)
def test_a_bad_units_link_value_is_said_escaped_and_engineering_is_kept():
    from app.ui.explorer import Explorer

    e = Explorer(query={"units": [b"<b>cgs</b>"]})
    assert e.state.units == "engineering"
    shown = e.units_title.object
    assert "Link value units: units must be one of engineering, SI" in shown
    assert "<b>cgs" not in shown and "&lt;b&gt;" in shown


@pytest.mark.slow  # builds an explorer (~1 s)
def test_the_plotted_data_and_the_report_follow_the_page(explorer):
    e = explorer
    e.set_units("SI")
    text = e.export.plotted_csv().getvalue()
    assert text.startswith("# vibring plotted data, SI units")
    header = next(line for line in text.splitlines() if not line.startswith("#")).split(",")
    assert "power design [W]" in header and "stiffness design [N/m]" in header
    report = e.export.report().getvalue()
    assert "SI\nunits" in report or "SI units" in report.replace("\n", " ")
    assert "N/µm" not in report and "µF" not in report and "mW" not in report
    e.set_units("engineering")
    report = e.export.report().getvalue()
    assert "N/µm" in report and "engineering" in report


def test_tolerance_spreads_are_typed_as_fractions_in_si():
    from app.ui.tolerances import Tolerances

    t = Tolerances(on_result=lambda result: None)
    t.widths["capacitance"].value = 5.0
    assert t.read().spreads == (("capacitance", ("normal", 0.05)),)
    t.set_units(SI)
    assert t.widths["capacitance"].value == 0.05
    assert t.widths["capacitance"].label.endswith("[-]") and t.widths["capacitance"].end == 1.0
    assert t.read().spreads == (("capacitance", ("normal", 0.05)),)
    t.widths["capacitance"].value = 5.0  # 500 %: refused, said in its units
    with pytest.raises(ValueError, match=r"^spread of capacitance must be in \[0, 1\]; got 5$"):
        t.read()


@pytest.mark.slow  # builds an explorer (~1 s)
def test_the_sensitivity_labels_and_the_map_follow_the_units(explorer):
    from vibring_core.local_sensitivity import spectra_sensitivity

    e = explorer
    result = spectra_sensitivity(e.state.spectra)
    e.sensitivity._drawn((None, None, "as built"), result)
    assert any("%" in label for label in e.sensitivity.view.source.data["label"])
    e.set_units("SI")
    assert not any("%" in label for label in e.sensitivity.view.source.data["label"])


# -- the command line -----------------------------------------------------------------
def test_the_cli_report_and_check_table_take_units(tmp_path, capsys):
    from app.cli import main

    assert main(["check", "--format", "text", "--units", "SI", "--capacitance", "1.6uF"]) in (0, 1)
    si = capsys.readouterr().out
    assert main(["check", "--format", "text", "--capacitance", "1.6uF"]) in (0, 1)
    engineering = capsys.readouterr().out
    power = next(line for line in si.splitlines() if line.split()[1:2] == ["resistor_power"])
    assert power.split()[5] == "W"
    power = next(line for line in engineering.splitlines()
                 if line.split()[1:2] == ["resistor_power"])
    assert power.split()[5] == "mW"
    out = tmp_path / "r.html"
    assert main(["report", "--units", "SI", "--output", str(out)]) == 0
    assert "N/µm" not in out.read_text() and "[N/m]" in out.read_text()


def test_the_cli_refuses_an_unknown_unit_system_in_one_line(capsys):
    from app.cli import main

    assert main(["report", "--units", "cgs"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "units must be one of engineering, SI; got 'cgs'" in err


def test_a_report_in_si_is_the_same_design_in_other_words():
    from app.ui.report import report_html
    from vibring_core.checks import design_checks

    design = Design(kappa=0.72, capacitance=1.6e-6)
    spectra = compute_spectra(design)
    checks = design_checks(design, spectra)
    si = report_html(design, spectra, checks, units=SI)
    engineering = report_html(design, spectra, checks)
    assert "1.6e-06 F" in si and "1.6 µF" in engineering
    assert f"Peak FT: {spectra.summary.peak_ft_db:.2f} dB" in si  # dB either way
