"""The explorer's "Measured data" card without a browser: records read and checked, the
points on plots (c) and (e), the fit loaded as the ring as built and kept as "calibrated"."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.ui.explorer import Explorer
from app.ui.measured import MAX_RECORDS, NAME, read_uploads

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = sorted((ROOT / "docs" / "examples" / "loadframe").glob("*.csv"))


@pytest.fixture(scope="module")
def phase2_example_files():
    """The example campaign (docs/examples/loadframe) as the dropper hands it over."""
    return {p.name: p.read_text() for p in EXAMPLE}


def test_dropped_records_are_read_and_shown_on_plots_c_and_e(phase2_example_files):
    e = Explorer()
    e.measured.dropper.set_files(phase2_example_files)
    assert len(e.measured.records) == 7 and not e.measured.message.visible
    assert not e.measured.fit_button.disabled
    ring_tests = [r for r in e.measured.records if r.test == "ring"]
    for key in ("loss", "stiffness"):
        view = e.plots.views[key]
        assert view.points_renderers[0] in view.figure.renderers
        assert len(view.points_source.data["f"]) == sum(len(r.dwells) for r in ring_tests)
    assert "measured ±1σ" in e.plots.legend.object
    # The y range holds the points and their bars.
    view = e.plots.views["stiffness"]
    assert view.figure.y_range.end >= max(view.points_source.data["hi"])


@pytest.mark.slow
def test_fit_loads_the_calibrated_ring_and_keeps_it(phase2_example_files):
    e = Explorer()
    e.measured.dropper.set_files(phase2_example_files)
    e.measured.run_fit()
    fit = e.measured.fit
    assert fit is not None and e.state.ring == fit.ring
    assert e.state.named[NAME] == fit.ring
    assert fit.ring.link_stiffness == pytest.approx(49e6, rel=0.02)
    page = e.measured.result.object
    assert "Calibrated ring" in page and "k_bl" in page and "residuals" in page
    # A slider afterwards moves from the calibrated ring.
    e._apply({"kappa": 0.6})
    assert e.state.ring.kappa == 0.6 and e.state.ring.k_sc == fit.ring.k_sc


@pytest.mark.slow
def test_a_bad_record_is_said_and_the_good_ones_stay(phase2_example_files):
    files = dict(phase2_example_files)
    files["<img src=x onerror=alert(1)>.csv"] = "# test: ring\n# link_angle_deg: 45\nfrequency_hz,time_s\n"
    files["angle.csv"] = files["cage.csv"].replace("# link_angle_deg: 45.0",
                                                   "# link_angle_deg: 30")
    e = Explorer()
    e.measured.dropper.set_files(files)
    assert len(e.measured.records) == 7
    shown = e.measured.message.object
    assert "&lt;img src=x onerror=alert(1)&gt;.csv: header: a ring test needs '# shunt:" \
        in shown and "<img" not in shown
    assert "angle.csv: header: link_angle_deg 30 differs" in shown
    records, problems = read_uploads({"x.tdms": b"not a tdms file"})
    assert records == [] and problems[0].startswith("x.tdms: no group has a frequency_hz channel")


def test_the_server_bounds_what_a_client_can_send():
    """A client that ignores the dropper's browser limits is stopped on the server."""
    import base64

    from app.ui.measured import MeasuredData

    m = MeasuredData(on_records=lambda r: None, on_fit=lambda f: None, start=lambda: None)
    d = m.dropper
    seen = []
    d.on_files(seen.append)
    for i in range(MAX_RECORDS + 2):
        d.receive({"name": f"f{i}.csv", "chunk": 1, "total": 1, "type": "text/csv",
                   "data": base64.b64encode(b"x").decode()})
    assert len(d.files) == MAX_RECORDS and d.received == MAX_RECORDS + 2
    assert "refused" in d.refused and "12 records" in d.refused
    assert len(seen[-1]) == MAX_RECORDS

@pytest.mark.browser
def test_upload_the_example_campaign_fit_and_read_the_parts(page, explorer_url):
    """In Chromium: drop the example campaign, see its points, fit, read the calibrated
    parts and the named design; a slider answers while the records are read."""
    from app.headless import wait_for_render

    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.get_by_text("Measured data (load frame)", exact=True).click()
    # The dropper's own input (in its shadow root), not the named-designs chooser.
    inputs = page.locator("input[type=file][data-vr-chunked]")
    inputs.first.wait_for(state="attached", timeout=10_000)
    inputs.first.set_input_files([str(p) for p in EXAMPLE])
    # The page answers while the records arrive and are read (a worker thread reads them).
    from browser_support import kappa_key_is_answered

    kappa_key_is_answered(page, timeout_ms=10_000)
    # The files arrive one by one, each read as it comes: all seven, five of them ring
    # tests of eight dwells each on plot (e).
    page.wait_for_function("() => { const s = Bokeh.documents[0].get_model_by_name("
                           "'points_stiffness'); return s && s.data.f.length === 40 }",
                           timeout=60_000)
    page.get_by_text("ring, resistive 140 Ω", exact=False).wait_for(timeout=10_000)
    page.get_by_role("button", name="Fit the ring to these tests").click()
    page.get_by_text("Calibrated ring", exact=False).wait_for(timeout=30_000)
    cell = page.locator("td[title^=\"the links' blocking stiffness\"]").first
    row = cell.locator("xpath=..").inner_text()
    assert "49.0" in row and "N/µm" in row and "✓" in row
    assert page.locator("text=calibrated").count() > 0
    page.wait_for_function("() => location.search.includes('ring_link_stiffness=')", timeout=10_000)
    assert page.console_errors == []
