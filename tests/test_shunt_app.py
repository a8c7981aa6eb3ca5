"""The shunt circuits in the CLI and the explorer (state, controls, and a real browser)."""

import json

import numpy as np
import pytest

from app.cli import main
from app.ui.explorer import Explorer
from vibring_core.links import parse_query
from app.ui.state import ExplorerState
from vibring_core import Design, compute_spectra
from vibring_core.shunt import SHUNTS

C = 1.6e-6


@pytest.fixture(scope="module")
def table10_case1():
    return dict(kappa=0.7, alpha=0.2, eta_b=0.0)


@pytest.mark.parametrize("kind", SHUNTS)
@pytest.mark.parametrize("kappa", [0.5, 0.7, 0.9])
def test_table10_case1_runs_with_every_shunt_from_the_cli(capsys, kind, kappa):
    argv = ["spectra", "--kappa", str(kappa), "--alpha", "0.2", "--eta-b", "0",
            "--capacitance", str(C), "--shunt", kind, "--shunt-tuning", "optimal"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    summary = out["summary"]
    expected = compute_spectra(Design(kappa=kappa, alpha=0.2, eta_b=0.0, capacitance=C,
                                      shunt=kind, shunt_tuning="optimal")).summary
    assert summary["peak_ft_db"] == pytest.approx(expected.peak_ft_db, abs=1e-12)
    assert summary["shunt_resistance_ohm"] == pytest.approx(expected.shunt_resistance_ohm)
    assert ("shunt_inductance_h" in summary) == (kind == "resonant")
    assert ("shunt_negative_capacitance_f" in summary) == (kind == "negative_capacitance")
    assert out["inputs"]["shunt"] == kind and out["inputs"]["shunt_tuning"] == "optimal"


def test_the_cli_names_what_a_circuit_needs(capsys):
    assert main(["spectra", "--shunt", "resonant"]) == 2
    assert capsys.readouterr().err.strip() == (
        "vibring: error: capacitance is needed by the resonant shunt: give the stack "
        "capacitance C in [1e-12, 1] F; got None")
    assert main(["spectra", "--shunt", "RL"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vibring: error: argument --shunt: invalid choice: 'RL'")
    assert "\n" not in err


@pytest.mark.slow
def test_a_link_with_manual_tuning_before_its_values_applies_whole():
    query = {"capacitance": [b"1.6e-06"], "shunt": [b"resonant"],
             "shunt_tuning": [b"manual"], "resistance": [b"70"], "inductance": [b"0.028"]}
    e = Explorer(query=query)
    assert e.state.errors == {}
    c = e.state.spectra.circuit
    assert (c.shunt, c.tuning, c.resistance, c.inductance) == ("resonant", "manual", 70.0,
                                                               0.028)
    # A bad circuit name in a link: its message, the default kept.
    values, errors = parse_query({"shunt": [b"<b>x</b>"]})
    bad = Explorer(query={"shunt": [b"<b>x</b>"]})
    assert bad.state.design.shunt == "resistive"
    assert "shunt must be one of" in bad.state.errors["shunt"]


def test_switching_to_manual_starts_from_the_tuned_values():
    s = ExplorerState()
    s.apply({"capacitance": C, "shunt": "resonant", "shunt_tuning": "optimal"})
    optimal = s.spectra.circuit
    outcome = s.apply({"shunt_tuning": "manual"})
    assert set(outcome.changed) == {"shunt_tuning", "resistance", "inductance"}
    assert s.design.resistance == pytest.approx(optimal.resistance, rel=1e-5)
    assert s.design.inductance == pytest.approx(optimal.inductance, rel=1e-5)
    assert s.spectra.summary.peak_ft_db == pytest.approx(
        compute_spectra(Design(capacitance=C, shunt="resonant", shunt_tuning="optimal"))
        .summary.peak_ft_db, abs=1e-3)
    # Another circuit while manual: its missing value from its rule.
    s.apply({"shunt": "negative_capacitance"})
    assert s.design.negative_capacitance == pytest.approx(1.2 * C)
    assert s.errors == {}


@pytest.mark.slow
def test_the_circuit_value_boxes_show_only_where_they_apply():
    e = Explorer()
    rows = e.controls.rows
    assert not any(rows[n].visible for n in ("resistance", "inductance",
                                             "negative_capacitance"))
    e._apply({"capacitance": C})
    e._apply({"shunt": "resonant"})
    e._apply({"shunt_tuning": "manual"})
    assert rows["resistance"].visible and rows["inductance"].visible
    assert not rows["negative_capacitance"].visible
    assert e.controls.widgets["inductance"].value != ""  # prefilled from the rule
    e._apply({"shunt_tuning": "rule"})
    assert not rows["resistance"].visible


@pytest.mark.slow
def test_compare_shunts_overlays_the_three_circuits_and_follows_the_hardware():
    e = Explorer()
    e.compare(True)
    assert not e.state.compare_shunts and e.compare_message.visible
    assert "capacitance is needed to compare shunts" in e.compare_message.object
    e._apply({"capacitance": C})
    e.compare_toggle.value = True
    assert e.state.compare_shunts and e.compare_table.visible
    overlays = e.state.overlays()
    assert [label for label, _ in overlays.values()] == [
        "resistive · rule", "resonant · rule", "negative capacitance · rule"]
    for (label, spectra), kind in zip(overlays.values(), SHUNTS):
        expected = compute_spectra(Design(capacitance=C, shunt=kind))
        np.testing.assert_allclose(spectra.force_transmissibility,
                                   expected.force_transmissibility, rtol=1e-12)
        assert f"{expected.summary.peak_ft_db:.2f} dB" in e.compare_table.object
    # Every line is on the plots, and the comparison follows a κ move.
    ft = e.plots.sources["ft"].data
    for slot, (_, spectra) in overlays.items():
        np.testing.assert_allclose(ft[slot], spectra.force_transmissibility_db, rtol=1e-6,
                                   atol=1e-4)
    e._apply({"kappa": 0.8})
    moved = e.state.overlays()["p1"][1]
    assert moved.inputs["kappa"] == 0.8 and moved.inputs["shunt"] == "resonant"
    assert "resonant · rule" in e.plots.legend.object
    # A preset takes the overlay slots back; clearing C ends the comparison.
    e.load_preset("case1")
    assert not e.state.compare_shunts and not e.compare_toggle.value
    assert not e.compare_table.visible
    e.load_preset("reset")
    e._apply({"capacitance": C})
    e.compare_toggle.value = True
    e._apply({"capacitance": None})
    assert not e.state.compare_shunts and not e.compare_toggle.value


def test_a_hand_tuned_design_compares_the_optimal_circuits():
    s = ExplorerState()
    s.apply({"capacitance": C, "shunt_tuning": "manual", "resistance": 150.0})
    s.compare(True)
    labels = list(s.shunt_comparison())
    assert labels == [f"{k.replace('_', ' ')} · optimal" for k in SHUNTS]


def test_table8_links_preset_lowers_the_coupling(table10_case1):
    s = ExplorerState()
    s.load_preset("table8")
    overlays = s.overlays()
    rigid, con10b, con11b = (spectra for _, spectra in overlays.values())
    assert rigid.derived.kappa_eff is None
    assert con10b.derived.kappa_eff < con11b.derived.kappa_eff < 0.72
    assert con10b.summary.peak_ft_db > rigid.summary.peak_ft_db  # softer links damp less
    e = Explorer()
    e._apply({"link_stiffness": 49e6})
    assert "<b>κ_eff</b>" in e.summary.derived.object and "<b>k_bl</b>" in e.summary.derived.object


@pytest.mark.browser
def test_choosing_a_shunt_and_comparing_in_the_browser(page, explorer_url):
    from app.headless import wait_for_render

    page.goto(explorer_url + "/?capacitance=1.6e-06")
    wait_for_render(page)
    page.get_by_role("combobox", name="Shunt circuit").select_option("resonant")
    expected = compute_spectra(Design(capacitance=C, shunt="resonant"))
    page.locator("#peak-ft", has_text=f"Peak FT: {expected.summary.peak_ft_db:.2f} dB"
                 ).wait_for(timeout=10_000)
    assert page.get_by_text("Shunt: resonant (rule)").count() == 1
    page.wait_for_function("() => location.search.includes('shunt=resonant')", timeout=5_000)
    # Manual tuning shows the circuit's boxes, filled with the rule's values.
    page.get_by_role("combobox", name="Shunt tuning").select_option("manual")
    box = page.get_by_role("textbox", name="L, shunt inductance [mH]", exact=True)
    box.wait_for(state="visible", timeout=10_000)
    assert float(box.input_value()) * 1e-3 == pytest.approx(expected.circuit.inductance,
                                                            rel=1e-5)
    page.get_by_role("button", name="Compare shunts (resistive, resonant, −C_n)").click()
    page.get_by_text("Shunt circuits on this hardware").wait_for(timeout=10_000)
    legend = page.locator(".vr-legend").inner_text()
    for label in ("resistive · optimal", "resonant · optimal", "negative capacitance · optimal"):
        assert label in legend
    assert page.console_errors == []


@pytest.mark.slow
def test_switching_circuits_leaves_no_stale_value_in_the_link_or_exports(page, explorer_url):
    """−C_n manual (R 61.18 Ω, C_n 1.92 µF), then resistive rule: the link, the named-design
    JSON, the report and the CLI carried resistance=61.1751; now no value the design does not
    use is anywhere, and switching back to manual starts from the tuned R_L^max."""
    import re
    import urllib.parse

    from app.headless import wait_for_render
    from app.ui.named import to_json
    from app.ui.report import report_html
    from vibring_core import design_checks

    page.goto(explorer_url + "/?capacitance=1.6e-06&shunt=negative_capacitance"
              "&shunt_tuning=manual&resistance=61.1751&negative_capacitance=1.92e-06")
    wait_for_render(page)
    page.wait_for_function("() => window.location.search.includes('resistance=61.1751')",
                           timeout=10_000)
    page.get_by_role("combobox", name="Shunt circuit").select_option("resistive")
    page.get_by_role("combobox", name="Shunt tuning").select_option("rule")
    expected = compute_spectra(Design(capacitance=C))
    page.locator("#peak-ft", has_text=f"Peak FT: {expected.summary.peak_ft_db:.2f} dB"
                 ).wait_for(timeout=15_000)
    # The link follows once the page rests: wait for both menus' changes in it (the default
    # circuit and tuning leave it), not only the first (the CI read it in between once).
    page.wait_for_function("() => !window.location.search.includes('shunt=') && "
                           "!window.location.search.includes('shunt_tuning=')", timeout=10_000)
    query = urllib.parse.parse_qs(urllib.parse.urlparse(page.url).query)
    assert not {"resistance", "inductance", "negative_capacitance"} & set(query), page.url
    # What the page's design exports: the same design, without the stale values.
    design = Design(**{k: float(v[0]) if k != "shunt" else v[0] for k, v in query.items()})
    assert "resistance" not in to_json({"d": design}).replace('"resistance": null', "")
    report = report_html(design, expected, design_checks(design, expected))
    assert "61.1751" not in report and "61.18" not in report
    assert re.search(r'title="shunt resistance in use">R = 174\.1 Ω<', report)
    page.get_by_role("combobox", name="Shunt tuning").select_option("manual")
    box = page.get_by_role("textbox", name="R, shunt resistance [Ω]", exact=True)
    box.wait_for(state="visible", timeout=10_000)
    assert float(box.input_value()) == pytest.approx(expected.derived.r_l_ohm, rel=1e-5)
    assert page.console_errors == []
