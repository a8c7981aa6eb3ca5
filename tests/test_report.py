"""The printable one-page report: the same file from the page and from `vibring report`."""

import re

import pytest

from app.cli import main
from app.ui.explorer import Explorer
from app.ui.report import report_html
from app.ui.series import PLOTS
from vibring_core.design import LIMITS, SHUNT, is_choice
from vibring_core import Design, compute_spectra, design_checks
from vibring_core.checks import verdict


def _report(design):
    spectra = compute_spectra(design)
    return report_html(design, spectra, design_checks(design, spectra)), spectra


def test_the_report_holds_inputs_headline_verdict_checks_and_five_plots():
    design = Design(kappa=0.9, capacitance=1.6e-6)
    text, spectra = _report(design)
    for name, p in Design.input_parameters().items():
        # The report's own inputs; the others only where they differ from the report's model.
        shown = f"<td>{p.label}</td>" in text
        extra = p.spec.group in (SHUNT, LIMITS) or p.allow_None or is_choice(p)
        assert shown == (not extra or name == "capacitance"), name
    assert f"Peak FT: {spectra.summary.peak_ft_db:.2f} dB" in text
    resonant = Design(kappa=0.9, capacitance=1.6e-6, shunt="resonant")
    other, _ = _report(resonant)
    assert "<td>shunt circuit</td><td>resonant</td>" in other
    assert "<td>shunt inductance</td>" not in other  # tuned by rule: the summary gives L
    assert f"R = {spectra.derived.r_l_ohm:.4g} Ω" in text  # the resistor as built: R_L^max
    checks = design_checks(design, spectra)
    assert f"Verdict: {verdict(checks)}" in text
    for c in checks:
        assert c.title in text
    assert text.count("<svg class=\"vr-plot\"") == len(PLOTS) == 5
    for spec in PLOTS:
        assert spec.title in text
    assert len(re.findall(r"<polyline ", text)) >= 8, "design and secondary lines drawn"
    assert "this design" in text and "no ring" in text, "a legend"
    assert not re.search(r"\b(nan|inf|infinity)\b", text, re.IGNORECASE)


def test_an_unbounded_baseline_is_a_gap_in_the_report_not_a_number():
    from test_properties import EXACT_RESONANCE

    text, _ = _report(Design(**EXACT_RESONANCE))
    assert "unbounded baseline" in text
    assert not re.search(r"\b(nan|inf|infinity)\b", text, re.IGNORECASE)


@pytest.mark.slow
def test_the_page_download_is_the_cli_report(tmp_path, capsys):
    e = Explorer(query={"kappa": [b"0.8"], "capacitance": [b"1e-06"]})
    from_page = e.export.report().getvalue()
    target = tmp_path / "design.html"
    assert main(["report", "--kappa", "0.8", "--capacitance", "1e-6", "--output",
                 str(target)]) == 0
    assert target.read_text(encoding="utf-8") == from_page


def test_report_bad_input_is_one_line(capsys):
    assert main(["report", "--kappa", "2"]) == 2
    assert capsys.readouterr().err.startswith("vibring: error: kappa must be in")


@pytest.mark.browser
@pytest.mark.parametrize("design", [
    Design(kappa=0.9, capacitance=1.6e-6),
    Design(kappa=0.72, capacitance=1.6e-6, shunt="negative_capacitance",
           shunt_tuning="manual", resistance=50.0, negative_capacitance=2e-6,
           link_stiffness=49e6, frequency_tuning="complex", stack_preload=300.0)])
def test_the_report_prints_on_one_a4_page(chromium, tmp_path, design):
    text, _ = _report(design)
    pages = _pages(chromium, tmp_path, text)
    assert pages == 1, f"{pages} pages"


def _pages(chromium, tmp_path, text):
    """The A4 landscape pages ``text`` prints on in Chromium."""
    path = tmp_path / "r.html"
    path.write_text(text, encoding="utf-8")
    page = chromium.new_page()
    page.goto(path.as_uri())
    pdf = page.pdf(landscape=True, format="A4")
    page.close()
    return len(re.findall(rb"/Type\s*/Page[^s]", pdf))


@pytest.mark.browser
def test_the_named_designs_print_on_a_page_of_their_own(chromium, tmp_path):
    """The design's page stays one page with the tolerance line under its headline; the named
    designs (results, inputs and parts side by side) follow on the second."""
    from app.ui.tolerances import Request, yield_html
    from vibring_core import tolerance

    design = Design(kappa=0.72, capacitance=1.6e-6, shunt="negative_capacitance",
                    shunt_tuning="manual", resistance=50.0, negative_capacitance=2e-6,
                    link_stiffness=49e6, frequency_tuning="complex", stack_preload=300.0)
    spectra = compute_spectra(design)
    checks = design_checks(design, spectra)
    request = Request(spreads=(("capacitance", ("normal", 0.05)),), n=64, seed=0,
                      target_db=None)
    line = yield_html(tolerance(design, request.as_dict(), n=64, seed=0), request)
    assert _pages(chromium, tmp_path, report_html(design, spectra, checks,
                                                  yield_html=line)) == 1
    named = {}
    for name, kappa in (("low", 0.5), ("high", 0.9)):
        d = Design(kappa=kappa, capacitance=1.6e-6)
        s = compute_spectra(d)
        named[name] = (s, design_checks(d, s))
    text = report_html(design, spectra, checks, named=named, yield_html=line)
    assert "Yield:" in text and 'id="named-inputs"' in text
    assert _pages(chromium, tmp_path, text) == 2


def test_the_report_carries_the_sensitivities_largest_first():
    """The tornado chart in numbers, in the order and with the labels the page draws; a move
    that makes the ring unstable reads "no peak", never a number."""
    from vibring_core.local_sensitivity import sensitivity

    design = Design(kappa=0.72, capacitance=1.6e-6, shunt="negative_capacitance",
                    shunt_tuning="manual", resistance=50.0, negative_capacitance=0.95 * 1.6e-6,
                    link_stiffness=49e6, stack_preload=300.0)
    text, _ = _report(design)
    line = re.search(r'<div class="parts" id="sensitivity">(.*?)</div>', text).group(1)
    assert line.startswith("<b>Sensitivity as built</b>")
    result = sensitivity(design)
    positions = [line.index(f"{label}: ") for label in result.labels()]
    assert positions == sorted(positions) and len(positions) >= 8
    assert line.count("no peak") == 2  # C + 5 % and C_n − 5 % cross the stability limit
    assert not re.search(r"\bnan\b", line)


@pytest.mark.slow
def test_the_page_report_prints_the_sensitivities_it_shows():
    """Re-tuned on the page: the report says so and has the re-tuned numbers (β ±2 % moves
    peak FT as built not at all: it is no part)."""
    from vibring_core.local_sensitivity import sensitivity

    e = Explorer(query={"kappa": [b"0.8"], "capacitance": [b"1.6e-06"]})
    assert "<b>Sensitivity as built</b>" in e.export.report().getvalue()
    e.sensitivity.mode.value = "re-tuned"
    text = e.export.report().getvalue()
    assert "<b>Sensitivity re-tuned</b>" in text
    retuned = sensitivity(e.state.design, mode="re-tuned")
    i = retuned.names.index("beta")
    assert (f"β ±2 %: {retuned.low[i]:+.2f} / {retuned.high[i]:+.2f}".replace("-", "−")
            in text)
