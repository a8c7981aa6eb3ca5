"""The design-space parts of the explorer in real headless Chromium: the map, a click on it,
the map following the other inputs, the tolerance band and yield, and "find the best design"."""

import urllib.parse

import numpy as np
import pytest
from browser_support import set_box

from app.headless import wait_for_render
from app.ui.map_settings import MapSettings, compute_map
from vibring_core import Design, compute_spectra, design_checks, tolerance

pytestmark = pytest.mark.browser


def _open(page, url, query=None):
    page.goto(url + "/" + ("?" + urllib.parse.urlencode(query) if query else ""))
    wait_for_render(page)


def _map_image(page) -> np.ndarray:
    data = page.evaluate("""() => {
      const im = Bokeh.documents[0].get_model_by_name('source_map').data.image[0];
      return {shape: im.shape, values: Array.from(im, v => Number.isNaN(v) ? null : v)}
    }""")
    values = np.array([np.nan if v is None else v for v in data["values"]], dtype=float)
    return values.reshape(data["shape"])


def _click_map(page, x: float, y: float) -> None:
    """A real mouse click on the map at data coordinates ``(x, y)``."""
    px, py = page.evaluate("""([x, y]) => {
      const fig = Bokeh.documents[0].get_model_by_name('plot_map');
      const v = Bokeh.index.find_one(fig);
      const r = v.canvas_view.el.getBoundingClientRect();
      return [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y)]
    }""", [x, y])
    page.mouse.click(px, py)


def test_the_map_renders_with_colour_bar_marker_and_regions(page, explorer_url):
    _open(page, explorer_url)
    image = _map_image(page)
    expected = compute_map(Design(), MapSettings())
    assert image.shape == (64, 64)
    # float32 on the wire: the cells equal the batched sweep to display precision
    np.testing.assert_allclose(image, expected.values, rtol=1e-6)
    bar = page.evaluate("""() => [...Bokeh.documents[0].all_models]
        .filter(m => m.type === 'ColorBar').map(m => m.title)""")
    assert bar == ["Peak FT [dB]"]
    marker = page.evaluate("() => { const d = Bokeh.documents[0].get_model_by_name("
                           "'source_map_design').data; return [d.x[0], d.y[0]] }")
    assert marker == [pytest.approx(0.7), pytest.approx(0.2)]
    fails = page.evaluate("() => Bokeh.documents[0].get_model_by_name("
                          "'source_map_fail_cells').data.left.length")
    assert fails > 0  # κ below 0.35 fails the reduction check at α up to 0.6
    caption = page.locator("text=click: move the design there").first.inner_text()
    assert "not sound (hatched)" in caption and "64×64" in caption
    assert page.console_errors == []


def test_a_click_on_the_map_moves_kappa_and_alpha(page, explorer_url):
    _open(page, explorer_url)
    before = page.locator("#peak-ft").inner_text()
    _click_map(page, 0.5, 0.3)
    page.wait_for_function("() => location.search.includes('alpha=0.3')", timeout=10_000)
    query = urllib.parse.parse_qs(page.evaluate("() => location.search")[1:])
    kappa, alpha = float(query["kappa"][0]), float(query["alpha"][0])
    # a click lands within a pixel of where it was aimed: 0.94/302 in κ, 0.6/181 in α
    assert kappa == pytest.approx(0.5, abs=0.01) and alpha == pytest.approx(0.3, abs=0.01)
    expected = compute_spectra(Design(kappa=kappa, alpha=alpha)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    assert page.locator("#peak-ft").inner_text() != before
    marker = page.evaluate("() => { const d = Bokeh.documents[0].get_model_by_name("
                           "'source_map_design').data; return [d.x[0], d.y[0]] }")
    assert marker == [pytest.approx(kappa), pytest.approx(alpha)]
    assert page.console_errors == []


def test_moving_an_axis_input_moves_the_marker_without_drawing_the_cells_again(page,
                                                                               explorer_url):
    """κ is the map's x axis: a step of it moves the marker only. The marker is drawn on the
    plot's overlay layer, so the cells, regions and colour bar (the primary layer) are not
    painted again at every step; the marker is seen where the design is."""
    _open(page, explorer_url)
    page.evaluate("""() => {
      const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('plot_map'));
      window.__paints = {primary: 0, overlays: 0};
      for (const layer of ['primary', 'overlays']) {
        const canvas = v.canvas_view[layer], prepare = canvas.prepare.bind(canvas);
        canvas.prepare = () => { window.__paints[layer] += 1; return prepare(); };
      }
    }""")
    assert set_box(page, "kappa", 0.5)
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('source_map_design')"
                           ".data.x[0] === 0.5", timeout=10_000)
    page.wait_for_function("() => window.__paints.primary + window.__paints.overlays > 0",
                           timeout=5_000)
    page.wait_for_timeout(300)
    paints = page.evaluate("() => window.__paints")
    assert paints["primary"] == 0 and paints["overlays"] >= 1, paints
    # the marker's white fill is on the overlay canvas where the design is (κ 0.5, α 0.2)
    alpha = page.evaluate("""() => {
      const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('plot_map'));
      const layer = v.canvas_view.overlays, ratio = layer.pixel_ratio;
      const x = v.frame.x_scale.compute(0.5) * ratio, y = v.frame.y_scale.compute(0.2) * ratio;
      return layer.canvas.getContext('2d').getImageData(x, y, 1, 1).data[3] }""")
    assert alpha > 200
    assert page.console_errors == []


def test_moving_beta_recomputes_the_map(page, explorer_url):
    _open(page, explorer_url)
    before = _map_image(page)
    assert set_box(page, "beta", 0.9)
    page.wait_for_function("() => location.search.includes('beta=0.9')", timeout=10_000)
    # a 24×24 preview while it moves, then the full map once the design rests
    page.wait_for_function("""(first) => {
      const m = Bokeh.documents[0].get_model_by_name('source_map');
      const im = m.data.image[0];
      return m.tags.includes('final') && im.shape[0] === 64 && im[0] !== first }""",
                           arg=float(before[0, 0]), timeout=10_000)
    after = _map_image(page)
    expected = compute_map(Design(beta=0.9), MapSettings())
    np.testing.assert_allclose(after, expected.values, rtol=1e-6)
    assert not np.allclose(after, before)


def test_map_settings_in_the_link_and_a_hostile_axis(page, explorer_url):
    _open(page, explorer_url, {"map_x": "beta", "map_y": "eta_b", "map_metric": "verdict",
                               "map_xr": "0.5:0.95"})
    bar = page.evaluate("""() => [...Bokeh.documents[0].all_models]
        .filter(m => m.type === 'ColorBar').map(m => m.title)""")
    assert bar == ["Verdict"]
    image = _map_image(page)
    assert set(np.unique(image)) <= {0.0, 1.0, 2.0}
    label = page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_map')"
                          ".below.find(m => m.axis_label !== undefined).axis_label")
    assert label == "β [-]"
    dialogs = []
    page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
    _open(page, explorer_url, {"map_x": "<img src=x onerror=alert(1)>", "map_yr": "1:0"})
    page.get_by_text("Design map", exact=True).first.click()
    message = page.locator("text=map x axis must be one of").first
    message.wait_for(timeout=5_000)
    assert "<img src=x onerror=alert(1)>" in message.inner_text()
    assert page.get_by_text("map range of alpha must lie in").count() == 1
    assert dialogs == []
    assert page.evaluate("() => document.querySelectorAll('img[src=x]').length") == 0


def test_the_tolerance_band_and_yield(page, explorer_url):
    _open(page, explorer_url, {"capacitance": "1.6e-06"})
    page.get_by_text("Tolerances", exact=True).click()
    box = page.get_by_role("textbox", name="C width [%]")
    box.fill("5")
    box.press("Enter")
    kappa = page.get_by_role("textbox", name="κ width [%]")
    kappa.fill("2")
    kappa.press("Enter")
    page.get_by_role("button", name="Show band and yield").click()
    page.wait_for_selector("#yield", timeout=20_000)
    # the spreads in the Tolerances group's order (κ first): the draws follow it
    expected = tolerance(Design(capacitance=1.6e-6),
                         {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)})
    # Issue 28 #3: the bold yield is the one without a warning (the README's), not the
    # share that passes with warnings.
    assert page.locator("#yield").inner_text() == f"Yield: {100 * expected.yield_sound:.1f} %"
    band = page.evaluate("""() => {
      const d = Bokeh.documents[0].get_model_by_name('band_source_ft').data;
      return [Array.from(d.lo), Array.from(d.hi), d.f.length]}""")
    low, high, size = np.array(band[0]), np.array(band[1]), band[2]
    assert low.size == size == 2001
    np.testing.assert_allclose(low, expected.ft_db_bands[0], rtol=1e-5, atol=1e-5)
    assert np.all(high >= low) and np.max(high - low) > 0.1
    shown = page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_ft').renderers"
                          ".some(r => r.name === 'band_ft' && r.visible)")
    assert shown
    page.get_by_role("button", name="Compare circuits under these spreads").click()
    table = page.locator("#tolerance-comparison")
    table.wait_for(timeout=60_000)
    text = table.inner_text()
    assert "resistive · rule" in text and "resonant · rule" in text
    assert page.console_errors == []


def test_find_the_best_design_loads_a_design_passing_every_check(page, explorer_url):
    _open(page, explorer_url)
    page.get_by_text("Find the best design", exact=True).first.click()
    page.get_by_role("button", name="Run the optimiser").click()
    page.locator("text=designs evaluated").first.wait_for(timeout=60_000)
    page.wait_for_function("() => !location.search.includes('beta=0.8')", timeout=10_000)
    query = urllib.parse.parse_qs(page.evaluate("() => location.search")[1:])
    values = {k: float(query[k][0]) for k in ("kappa", "alpha", "beta") if k in query}
    design = Design(**values)
    checks = design_checks(design, compute_spectra(design))
    assert all(c.status in ("pass", "info") for c in checks), [(c.id, c.status) for c in checks]
    verdict = page.locator("#verdict").inner_text()
    assert verdict == "Verdict: sound"
    assert page.locator("table.vr-named").first.inner_text().count("optimum") == 1
    marked = page.evaluate("() => Bokeh.documents[0].get_model_by_name('source_map_others')"
                           ".data.label")
    assert "optimum" in marked
    assert page.console_errors == []


def test_long_work_shows_progress_and_the_controls_still_answer(page, explorer_url):
    """The optimiser on the resonant circuit (a few seconds on the batched path) shows its
    progress bar, and a κ key meanwhile is answered at once; the result arrives after."""
    _open(page, explorer_url, {"capacitance": "1.6e-06", "shunt": "resonant"})
    page.get_by_text("Find the best design", exact=True).first.click()
    page.get_by_role("button", name="Run the optimiser").click()
    page.locator("progress").first.wait_for(state="visible", timeout=5_000)  # running
    from app.ui.controls import label

    handle = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    handle.focus()
    start = page.evaluate("() => performance.now()")
    page.keyboard.press("ArrowRight")
    expected = compute_spectra(Design(capacitance=1.6e-6, shunt="resonant", kappa=0.71))
    page.locator("#peak-ft", has_text=f"Peak FT: {expected.summary.peak_ft_db:.2f} dB").wait_for(
        timeout=5_000)
    answered = page.evaluate("() => performance.now()") - start
    assert page.locator("text=designs evaluated").count() == 0  # still optimising
    assert answered < 3_000, f"κ answered after {answered:.0f} ms while the optimiser ran"
    page.locator("text=designs evaluated").first.wait_for(timeout=120_000)


def _map_picture(page) -> np.ndarray:
    """The drawn map figure right of its frame (the colour bar, its labels and the toolbar)
    as an RGB array."""
    import io

    from PIL import Image

    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('source_map')"
                           ".tags.includes('final')", timeout=20_000)
    page.wait_for_timeout(500)
    box = page.evaluate("""() => {
      const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('plot_map'));
      const r = v.canvas_view.el.getBoundingClientRect();
      return {x: r.left + v.frame.bbox.right + 1, y: r.top,
              width: r.width - v.frame.bbox.right - 1, height: r.height} }""")
    png = page.screenshot(clip=box)  # right of the map's frame: the colour bar and its labels
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _colour_bar_region(picture: np.ndarray, width: int = 24) -> np.ndarray:
    """The colour bar's gradient and the ``width`` px of tick labels right of it, found by
    the gradient's columns (viridis: yellow at the top, dark purple at the bottom); not the
    toolbar, which shows only under the mouse."""
    yellow = (picture[:, :, 0] > 200) & (picture[:, :, 1] > 200) & (picture[:, :, 2] < 90)
    rows, cols = np.nonzero(yellow)  # the picture starts right of the map's frame
    top, left = int(rows.min()), int(cols.min())
    return picture[top:top + 150, left:left + 10 + width]


def test_the_colour_bar_after_the_verdict_is_the_new_metric_s(page, explorer_url):
    """Issue 28 #1: after the Verdict metric, the frequency-error map's colour bar kept the
    verdict's words (or showed no numbers); a fresh page was right. Drawn, not only modelled:
    the switched page's map picture equals a fresh page's."""
    _open(page, explorer_url, {"map_metric": "verdict"})
    _map_picture(page)
    page.get_by_text("Design map", exact=True).first.click()
    page.get_by_label("Map metric").select_option(
        label="Peak-frequency error f_peak/f_n − 1 [%]")
    page.wait_for_function("() => [...Bokeh.documents[0].all_models].some(m => m.type === "
                           "'ColorBar' && m.title.startsWith('Peak-frequency'))",
                           timeout=20_000)
    page.wait_for_timeout(2000)  # the new map's values drawn (its tags stay "final")
    switched = _map_picture(page)
    _open(page, explorer_url, {"map_metric": "peak_ft_frequency_error"})
    fresh = _map_picture(page)
    a, b = _colour_bar_region(switched), _colour_bar_region(fresh)
    assert a.shape == b.shape
    # Measured: 0.6 with the fix (anti-aliasing), 5.4 before it (the labels differ).
    assert np.abs(a - b).mean() < 1.5, np.abs(a - b).mean()  # the same ticks, drawn


def test_the_map_hover_names_the_check(page, explorer_url):
    """Issue 28 #2: hover gave κ, α and the value but not which check warns or fails."""
    from app.ui.map_settings import WARN_CODE
    from vibring_core.checks import TITLES

    _open(page, explorer_url)
    _map_picture(page)  # the full map drawn
    data = compute_map(Design(), MapSettings())
    for verdict, word in ((1, "warns: "), (2, "fails: ")):
        j, i = np.argwhere(data.verdict == verdict)[len(np.argwhere(data.verdict == verdict))
                                                     // 2]
        code = data.why[j, i]
        name = TITLES[data.checks[code - WARN_CODE if verdict == 1 else code]]
        px, py = page.evaluate("""([x, y]) => {
          const fig = Bokeh.documents[0].get_model_by_name('plot_map');
          const v = Bokeh.index.find_one(fig);
          const r = v.canvas_view.el.getBoundingClientRect();
          return [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y)]
        }""", [float(data.x[i]), float(data.y[j])])
        page.mouse.move(px, py)
        page.get_by_text(word + name, exact=True).first.wait_for(timeout=5_000)
    assert page.console_errors == []


def test_design_numbers_and_the_tornado_are_not_cut_at_1280x800(laptop_page, explorer_url):
    """Issue 28 #5: at 1280×800 the Design numbers' units were cut ("2.533 k", "177.8 N/µ")
    under the tornado, whose title and caption were truncated. Every value of the table lies
    inside its pane, the tornado's title fits its canvas, and its caption is whole."""
    page = laptop_page
    _open(page, explorer_url, {"capacitance": "1.6e-06"})
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('plot_sensitivity')"
                           ".title.text.startsWith('Sensitivity as built')", timeout=20_000)
    page.wait_for_timeout(500)
    table = page.evaluate("""() => {
      let host = null;
      const walk = (r) => { for (const e of r.querySelectorAll('*')) {
        if (e.shadowRoot) { if (e.shadowRoot.textContent.includes('Design numbers (Table 10'))
          host = host || e; walk(e.shadowRoot) } } };
      walk(document);
      const inner = [...host.shadowRoot.querySelectorAll('*')].find(
        e => e.shadowRoot && e.shadowRoot.querySelector('table')) || host;
      const root = inner.shadowRoot || host.shadowRoot;
      const box = inner.getBoundingClientRect();
      const values = [...root.querySelectorAll('tr > td:last-child')].map(td => {
        const r = td.getBoundingClientRect(); return [td.textContent, r.right] });
      return {right: box.right, values: values} }""")
    assert len(table["values"]) >= 10
    cut = [text for text, right in table["values"] if right > table["right"] + 0.5]
    assert cut == [], f"values past the pane's edge ({table['right']:.0f} px): {cut}"
    assert any(text == "177.8 N/µm" for text, _ in table["values"])
    title = page.evaluate("""() => {
      const fig = Bokeh.documents[0].get_model_by_name('plot_sensitivity');
      const v = Bokeh.index.find_one(fig);
      const ctx = document.createElement('canvas').getContext('2d');
      ctx.font = 'bold 13px helvetica';
      return {text: fig.title.text, width: ctx.measureText(fig.title.text).width,
              room: v.frame.bbox.width + v.frame.bbox.left} }""")
    assert title["width"] <= title["room"], title
    caption = page.locator("text=orange: input + tol").first
    assert "blue: input − tol" in caption.inner_text()
    assert caption.evaluate("e => e.scrollWidth <= e.clientWidth + 1")


def test_the_map_downloads_from_its_card(page, explorer_url):
    """The Design map card's downloads give the shown map's sweep: one row per cell, the
    map's axes first, every metric and check status (what `vibring sweep` writes)."""
    import xarray as xr

    _open(page, explorer_url, {"capacitance": "1.6e-06"})
    page.get_by_text("Design map", exact=True).first.click()
    with page.expect_download(timeout=20_000) as info:
        page.get_by_role("button", name="Download the map (CSV)").click()
    assert info.value.suggested_filename == "vibring-map.csv"
    with open(info.value.path(), encoding="utf-8") as fh:
        text = fh.read()
    rows = [line for line in text.splitlines() if not line.startswith("#")]
    assert rows[0].split(",")[:2] == ["kappa", "alpha"] and "peak_ft_db" in rows[0]
    assert len(rows) == 1 + 64 * 64 and "# capacitance = 1.6e-06" in text
    with page.expect_download(timeout=20_000) as info:
        page.get_by_role("button", name="Download the map (netCDF)").click()
    assert info.value.suggested_filename == "vibring-map.nc"
    with xr.open_dataset(info.value.path(), engine="scipy") as opened:
        data = opened.load()
    assert dict(data.sizes) == {"kappa": 64, "alpha": 64}
    np.testing.assert_allclose(data["peak_ft_db"].values.T, _map_image(page), rtol=1e-6)
    assert page.console_errors == []
