"""The explorer in real headless Chromium (Debian's package, driven by Playwright)."""

import json
import urllib.parse

import pytest
from browser_support import set_box

from app.headless import wait_for_render
from vibring_core import Design, compute_spectra
from vibring_core.export import checks_json, spectra_csv, spectra_json
from vibring_core.checks import design_checks

pytestmark = pytest.mark.browser


def _peak_text(page):
    return page.locator("#peak-ft").inner_text()


def _js_column(page, source, column):
    return page.evaluate(
        "([s, c]) => Array.from(Bokeh.documents[0].get_model_by_name(s).data[c])",
        [source, column])


def _open(page, url, query=None):
    page.goto(url + "/" + ("?" + urllib.parse.urlencode(query) if query else ""))
    wait_for_render(page)


def test_page_loads_without_console_errors(page, explorer_url):
    _open(page, explorer_url)
    assert page.console_errors == []
    expected = compute_spectra(Design()).summary.peak_ft_db
    assert _peak_text(page) == f"Peak FT: {expected:.2f} dB"
    for label in ("κ, stack coupling factor [-]", "α, cage stiffness ratio [-]",
                  "φ, link angle [deg]", "β, frequency ratio [-]"):
        assert page.get_by_text(label).count() >= 1, label
    assert page.locator("text=PASS").count() >= 1 or page.locator(".vr-pass").count() >= 1


def test_kappa_slider_by_keyboard_changes_plots_and_peak(page, explorer_url):
    _open(page, explorer_url)
    before_y = _js_column(page, "source_ft", "y")
    before_text = _peak_text(page)
    handle = page.get_by_role("slider").first
    handle.focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")
    expected = compute_spectra(Design(kappa=0.75)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    after_y = _js_column(page, "source_ft", "y")
    assert after_y != before_y
    assert _peak_text(page) != before_text
    page.wait_for_function("() => location.search.includes('kappa=0.75')", timeout=5_000)
    assert page.console_errors == []


def test_url_state_reproduces_a_design(page, explorer_url):
    query = {"kappa": "0.9", "alpha": "0.1", "beta": "0.75", "eta_b": "0"}
    _open(page, explorer_url, query)
    expected = compute_spectra(Design(kappa=0.9, alpha=0.1, beta=0.75, eta_b=0.0)).summary
    assert _peak_text(page) == f"Peak FT: {expected.peak_ft_db:.2f} dB"
    assert page.get_by_text("unbounded baseline").count() == 1


def test_invalid_url_value_shows_message_and_keeps_default(page, explorer_url):
    _open(page, explorer_url, {"kappa": "1.7", "alpha": "abc"})
    assert page.get_by_text("kappa must be in [0.001, 0.999]; got 1.7").count() == 1
    assert page.get_by_text("Link value alpha: must be a number; got 'abc'").count() == 1
    expected = compute_spectra(Design()).summary.peak_ft_db
    assert _peak_text(page) == f"Peak FT: {expected:.2f} dB"
    assert "NaN" not in page.locator("body").inner_text()


def test_preset_overlays_three_designs_and_reset(page, explorer_url):
    _open(page, explorer_url)
    page.get_by_role("button", name="Report case 1 (κ sweep)").click()
    expected = compute_spectra(Design(eta_b=0.0)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    overlay = _js_column(page, "source_ft", "p2")
    ref = compute_spectra(Design(kappa=0.9, eta_b=0.0))
    assert overlay == pytest.approx(list(20 * __import__("numpy").log10(
        abs(ref.force_transmissibility))), rel=1e-6, abs=1e-5)
    visible = page.evaluate(
        "() => Bokeh.documents[0].get_model_by_name('plot_ft').renderers"
        ".filter(r => r.visible && r.data_source.name === 'source_ft').length")
    assert visible == 5, "with ring, baseline and the three κ designs"
    page.get_by_role("button", name="Reset").click()
    default = compute_spectra(Design()).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {default:.2f} dB").wait_for(timeout=10_000)


def test_downloads_match_the_cli(page, explorer_url):
    _open(page, explorer_url, {"kappa": "0.8", "points": "201"})
    design = Design(kappa=0.8, points=201)
    spectra = compute_spectra(design)
    for label, expected in (("Spectra CSV", spectra_csv(spectra)),
                            ("Spectra JSON", spectra_json(spectra)),
                            ("Checks JSON", checks_json(design_checks(design, spectra)))):
        with page.expect_download(timeout=15_000) as info:
            page.get_by_role("button", name=label).click()
        with open(info.value.path(), encoding="utf-8") as fh:
            text = fh.read()
        if label == "Spectra CSV":
            assert text == expected
        else:
            assert json.loads(text) == json.loads(expected)


def test_stylesheet_fix_is_active_and_plots_repaint_once_per_update(page, explorer_url):
    """The BokehJS fix (app/bokeh_fixes.py) is installed, and a κ step paints each plot once:
    the y ranges arrive with the data instead of changing during the paint."""
    _open(page, explorer_url)
    assert page.evaluate("(m) => Bokeh.require('core/dom').InlineStyleSheet.prototype[m]",
                         __import__("app.patches.bokehjs", fromlist=["MARKER"]).MARKER) is True
    page.evaluate("""() => { window.__paints = 0;
      const PV = Bokeh.require("models/plots/plot_canvas").PlotView;
      const paint = PV.prototype.paint;
      PV.prototype.paint = function () { window.__paints++; return paint.call(this) } }""")
    before = _peak_text(page)
    page.get_by_role("slider").first.focus()
    page.keyboard.press("ArrowRight")
    page.locator("#peak-ft").filter(has_not_text=before).wait_for(timeout=10_000)
    page.wait_for_timeout(500)
    paints = page.evaluate("() => window.__paints")
    # One per plot that changed: the five spectra and the map (its marker moved); the
    # sensitivities follow 250 ms after the step and may paint inside the window too; a
    # layout shift (a headline wrapping differently) may add one or two. With ranges that
    # change during the paint, every plot paints twice: 12 or more.
    assert 6 <= paints <= 9, f"{paints} paints for 6-7 plots"


def _kappa_left(page, steps: int) -> None:
    """κ ``steps`` arrow keys to the left, and the headline changed."""
    before = _peak_text(page)
    page.get_by_role("slider").first.focus()
    for _ in range(steps):
        page.keyboard.press("ArrowLeft")
    page.locator("#peak-ft").filter(has_not_text=before).wait_for(timeout=10_000)


POSITIONS_JS = """() => { const out = []; const walk = (root) => {
  for (const el of root.querySelectorAll('*')) { if (el.shadowRoot) {
    const sheet = [...el.shadowRoot.querySelectorAll('style')].find(s => s.dataset.css === 'position')
    if (el.className === 'bk-GlyphRenderer' && sheet) out.push(sheet.textContent.replace(/\\s+/g, ' '))
    walk(el.shadowRoot) } } }
  walk(document); return out }"""


def test_stylesheet_fix_writes_a_position_after_the_task_and_other_sheets_at_once(
        page, explorer_url):
    """Workaround 3: a renderer's ``position`` sheet takes its new text in a task after the
    one that wrote it (a frame's paints read clean styles); any other sheet at once; a
    write of the same text is no write."""
    _open(page, explorer_url)
    seen = page.evaluate("""async () => {
      const Sheet = Bokeh.require('core/dom').InlineStyleSheet
      const position = new Sheet('', 'position'), other = new Sheet('')
      document.head.append(position.el, other.el)
      position.replace(':host { top: 1px; }'); other.replace(':host { top: 2px; }')
      const during = [position.el.textContent, other.el.textContent]
      position.replace(':host { top: 3px; }')  // the last of a task's writes is the one kept
      await new Promise(resolve => setTimeout(resolve, 0))
      const after = position.el.textContent
      let writes = 0
      new MutationObserver(() => writes++).observe(other.el, {childList: true, characterData: true, subtree: true})
      other.replace(':host { top: 2px; }')
      await new Promise(resolve => setTimeout(resolve, 0))
      position.el.remove(); other.el.remove()
      return {during, after, writes} }""")
    assert seen["during"] == ["", ":host { top: 2px; }"]
    assert seen["after"] == ":host { top: 3px; }"
    assert seen["writes"] == 0


def test_glyph_renderers_take_their_new_boxes_after_a_step(page, explorer_url):
    """With their writes after the paint, the glyph renderers' elements still follow the data:
    a κ step moves the FT line's box, and every written box is a finite one."""
    _open(page, explorer_url)
    before = page.evaluate(POSITIONS_JS)
    assert any("top:" in text for text in before)
    _kappa_left(page, 3)
    page.wait_for_timeout(500)
    after = page.evaluate(POSITIONS_JS)
    assert len(after) == len(before)
    assert after != before, "the boxes follow the new data"
    assert not any("NaN" in text or "Infinity" in text for text in after)


def test_zoomed_y_axis_survives_a_slider_step_and_reset_refits(page, explorer_url):
    """Zoom a plot's y axis in the browser, move κ: the zoom stays; the reset tool then fits the
    current data (the server keeps the reset target up to date)."""
    _open(page, explorer_url)
    get = "() => { const r = Bokeh.documents[0].get_model_by_name('plot_ft').y_range; " \
          "return [r.start, r.end] }"
    page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_ft').y_range"
                  ".setv({start: -5, end: 5})")
    page.wait_for_timeout(300)  # the zoom reaches the server
    _kappa_left(page, 3)
    page.wait_for_timeout(300)
    assert page.evaluate(get) == [-5, 5], "the user's zoom is kept"
    # What the reset tool does to a Range1d.
    page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_ft').y_range.reset()")
    page.wait_for_timeout(300)
    start, end = page.evaluate(get)
    ft = _js_column(page, "source_ft", "y")
    baseline = [v for v in _js_column(page, "source_ft", "baseline") if v == v]
    assert start < min(ft + baseline) and max(ft + baseline) < end
    assert end - start > 20, "fitted to the data, not the zoom"


def test_fast_drag_ends_on_the_released_value(page, explorer_url):
    """A quick drag sends a burst of changes; each is answered at once (no debounce), bursts
    coalesce, and when the hand stops the page shows the design at the released value."""
    from app.ui.controls import label

    _open(page, explorer_url)
    handle = page.get_by_role("slider").first
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for i in range(1, 41):
        page.mouse.move(x - 3 * i, y)  # ~120 px to the left in 40 quick steps
    page.mouse.up()
    kappa = None
    for _ in range(50):  # settle: the server has answered the last change
        page.wait_for_timeout(200)
        text = _peak_text(page)
        kappa = page.evaluate(
            "(title) => [...Bokeh.documents[0].all_models].find(m => m.label === title && "
            "m.step !== undefined).value", label(Design.param["kappa"]))  # the κ slider
        expected = compute_spectra(Design(kappa=round(kappa, 2))).summary.peak_ft_db
        if text == f"Peak FT: {expected:.2f} dB":
            break
    assert kappa < 0.65, "the drag moved κ down"
    assert text == f"Peak FT: {expected:.2f} dB"
    assert page.console_errors == []


# -- the explorer never misleads -------------------------------------------------------------------
_spinner = set_box


def _text_box(page, name, text):
    """Type ``text`` into the text box of design input ``name`` and press Enter."""
    label = Design.param[name]
    from app.ui.controls import label as control_label

    from app.ui.controls import COLLAPSED

    box = page.get_by_label(control_label(label), exact=True)
    if label.spec.group in COLLAPSED and box.count() == 0:  # its card opened first
        page.get_by_text(label.spec.group, exact=True).click()
        box.wait_for(timeout=10_000)
    box.fill(text)
    box.press("Enter")


def test_a_zoomed_frequency_axis_stays_while_kappa_moves(page, explorer_url):
    _open(page, explorer_url)
    get = "() => { const r = Bokeh.documents[0].get_model_by_name('plot_ft').x_range; " \
          "return [r.start, r.end] }"
    page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_ft').x_range"
                  ".setv({start: 212, end: 3278})")  # what a box zoom does
    page.wait_for_timeout(300)
    before = _peak_text(page)
    page.get_by_role("slider").first.focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    page.locator("#peak-ft").filter(has_not_text=before).wait_for(timeout=10_000)
    page.wait_for_timeout(400)
    assert page.evaluate(get) == [212, 3278], "every x axis keeps the zoom"


def test_the_url_always_reproduces_what_is_shown(page, explorer_url):
    _open(page, explorer_url)
    _text_box(page, "capacitance", "1.6")
    page.locator("#peak-ft").wait_for()
    page.wait_for_function("() => location.search.includes('capacitance=1.6e-06')",
                           timeout=5_000)
    assert _spinner(page, "deflection_ratio", 0.005)
    page.wait_for_function("() => location.search.includes('deflection_ratio=0.005')",
                           timeout=5_000)
    _text_box(page, "capacitance", "")
    page.wait_for_function("() => !location.search.includes('capacitance')", timeout=5_000)
    _text_box(page, "points", "25")
    page.wait_for_function("() => location.search.includes('points=25')", timeout=5_000)
    page.get_by_role("button", name="Reset").click()
    page.wait_for_function("() => !location.search.includes('points') && "
                           "!location.search.includes('deflection_ratio')", timeout=5_000)
    shown = _peak_text(page)
    url = page.url
    page.goto(url)
    wait_for_render(page)
    assert _peak_text(page) == shown, "opening the URL gives the same headline"


def test_a_rejected_value_message_goes_with_the_next_accepted_edit(page, explorer_url):
    _open(page, explorer_url)
    _text_box(page, "f_min", "20000")
    message = page.get_by_text("f_min must be less than f_max=10000 Hz")
    message.wait_for(timeout=10_000)
    page.get_by_role("slider").first.focus()
    page.keyboard.press("ArrowRight")
    message.wait_for(state="detached", timeout=10_000)


def test_the_ratings_card_sends_its_boxes_when_opened_and_they_answer(page, explorer_url):
    """The collapsed ratings card's boxes reach the page only once it is opened; then a
    typed value is checked like any other (its message under its box, the design kept)."""
    from app.ui.controls import label as control_label
    from vibring_core.design import LIMITS

    _open(page, explorer_url)
    name = Design.groups()[LIMITS][0]
    box = page.get_by_label(control_label(Design.param[name]), exact=True)
    assert box.count() == 0, "not on the page before the card is opened"
    page.get_by_text(LIMITS, exact=True).click()
    box.wait_for(timeout=10_000)
    peak = _peak_text(page)
    _text_box(page, name, "-5")
    page.get_by_text(f"{name} must be in").wait_for(timeout=10_000)
    assert _peak_text(page) == peak
    assert page.console_errors == []


def test_the_checks_are_a_list_whose_items_are_laid_out_when_in_view(page, explorer_url):
    """The checks pane is redrawn at every step: one list item a check, each laid out only
    when it is in view (``content-visibility: auto``); scrolled to, the last one shows whole,
    and a step's new margins are in the items."""
    _open(page, explorer_url)
    checks = design_checks(Design())
    items = page.locator("li[data-check]")
    assert items.count() == len(checks)
    assert items.first.evaluate("el => getComputedStyle(el).contentVisibility") == "auto"
    last = items.nth(len(checks) - 1)
    last.scroll_into_view_if_needed()
    assert last.bounding_box()["height"] > 20
    assert checks[-1].title in last.inner_text()
    assert checks[-1].message_in() in last.inner_text()
    first = items.first.inner_text()
    page.get_by_role("slider").first.focus()
    page.keyboard.press("ArrowLeft")
    moved = design_checks(Design(kappa=0.69))[0]
    page.locator("li[data-check]", has_text=moved.message_in()).first.wait_for(timeout=10_000)
    assert items.first.inner_text() != first
    assert page.console_errors == []


def test_the_verdict_says_when_a_ring_makes_things_worse(page, explorer_url):
    _open(page, explorer_url, {"kappa": "0.03"})
    assert page.locator("#verdict").inner_text() == "Verdict: not sound"
    assert page.get_by_text("makes the vibration worse than no ring").count() == 1


def test_named_designs_in_the_page(page, explorer_url):
    _open(page, explorer_url)
    box = page.get_by_label("Name this design", exact=True)
    box.fill("ceramic <i>κ</i>")
    box.press("Enter")
    page.get_by_role("button", name="Save as named design").click()
    page.get_by_text("Named designs (Δ to this design)").wait_for(timeout=10_000)
    page.get_by_role("slider").first.focus()
    page.keyboard.press("ArrowRight")
    page.locator(".vr-named td", has_text="ceramic <i>κ</i>").wait_for(timeout=10_000)
    page.locator(".vr-legend", has_text="ceramic <i>κ</i>").wait_for(timeout=10_000)
    visible = page.evaluate(
        "() => Bokeh.documents[0].get_model_by_name('plot_ft').renderers"
        ".filter(r => r.visible && r.data_source.name === 'source_ft').length")
    assert visible == 3, "ring, baseline and the named design"
    assert page.console_errors == []


def test_every_slider_handle_has_its_controls_name_for_screen_readers(page, explorer_url):
    """Bokeh's slider handles have role=slider and no name: each gets its control's label, so
    a screen reader (and Playwright's role query) finds "κ, stack coupling factor [-]"."""
    from app.ui.controls import label

    _open(page, explorer_url)
    sliders = [p for p in Design.input_parameters().values() if p.spec.control == "slider"]
    for p in sliders:
        page.get_by_role("slider", name=label(p), exact=True).wait_for(timeout=10_000)
    handle = page.get_by_role("slider", name=label(Design.param["alpha"]), exact=True)
    handle.focus()
    page.keyboard.press("ArrowRight")
    expected = compute_spectra(Design(alpha=0.21)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)


#: Bokeh models in the document the browser first builds and paints: issue 26 asks for at
#: most 250 (236 measured: 511 before the figures shared their stateless models; 461 before
#: what is below the fold followed the first paint, `Explorer.show_rest`; 360 with the zoom
#: boxes' handles shared and the frequency grid's card collapsed; 290 with each slider one
#: component, `app.ui.slider`, and the hand-tuned circuit's boxes joining on first showing;
#: 236 with the design map, computed after the first paint anyway, following it; 131 with
#: the four plots after the first following it too; 130 without the browser-info model;
#: 109 with the controls' cards below the fold following it, `FIRST_PAINT_CARDS`).
MOST_MODELS_AT_FIRST_PAINT = 110
#: The whole page once what is below the fold has followed (the collapsed cards are filled
#: when opened; 383 measured).
MOST_MODELS_IN_ALL = 390

#: Counts the models of the first document the page builds, before any update reaches it.
FIRST_DOCUMENT = """
window.__vibringFirst = null
window.__vibringFirstPlots = null
const poll = setInterval(() => {
  const d = window.Bokeh && window.Bokeh.documents && window.Bokeh.documents[0]
  if (d) {
    window.__vibringFirst = d._all_models.size
    window.__vibringFirstPlots = [...d._all_models.values()]
      .filter(m => m.type === "Figure").map(m => m.name)
    clearInterval(poll)
  }
}, 1)
"""


def test_the_page_holds_at_most_the_ratchet_s_models_at_first_paint(page, explorer_url):
    page.add_init_script(FIRST_DOCUMENT)
    page.goto(explorer_url + "/")
    page.wait_for_selector("#peak-ft")
    wait_for_render(page)
    first = page.evaluate("() => window.__vibringFirst")
    after = page.evaluate("() => Bokeh.documents[0]._all_models.size")
    assert first is not None and first <= MOST_MODELS_AT_FIRST_PAINT, first
    # The first paint has the verdict's plot; the four others follow it.
    assert page.evaluate("() => window.__vibringFirstPlots") == ["plot_ft"]
    for name in ("plot_compliance", "plot_loss", "plot_power", "plot_stiffness"):
        assert page.evaluate("(n) => Bokeh.documents[0].get_model_by_name(n) !== null", name)
    # What followed the first paint came: the design map, the sensitivities, the exports.
    for name in ("source_map", "plot_sensitivity"):
        assert page.evaluate("(n) => Bokeh.documents[0].get_model_by_name(n) !== null", name)
    assert page.get_by_text("Spectra CSV", exact=True).count() == 1
    assert first < after <= MOST_MODELS_IN_ALL, (first, after)


def test_the_components_scripts_come_once_each_as_files_not_in_the_page(page, explorer_url):
    """The sliders', the viewport's and the dropper's scripts are files the page fetches once
    each (Panel's ``_bundle``), not their text sent and compiled with every component; the
    page asks for no browser info."""
    page.goto(explorer_url + "/")
    page.wait_for_selector("#peak-ft")
    wait_for_render(page)
    esm = page.evaluate("""() => [...Bokeh.documents[0]._all_models.values()]
        .filter(m => m.type === 'panel.models.esm.ReactiveESM')
        .map(m => [m.class_name, m.bundle, m.esm])""")
    # (the dropper is in the load frame's card, sent when that card is first opened)
    assert {"NumberSlider", "Viewport"} <= {name for name, _, _ in esm} <= {
        "NumberSlider", "Viewport", "RecordsDropper"}
    assert len([e for e in esm if e[0] == "NumberSlider"]) >= 9
    for name, bundle, script in esm:
        assert bundle == "url" and script.startswith("./components/app.ui.") and \
            script.endswith(".js"), (name, bundle, script[:80])
    fetched = page.evaluate("""() => performance.getEntriesByType('resource')
        .map(e => new URL(e.name).pathname).filter(p => p.startsWith('/components/app.ui.'))""")
    assert sorted(fetched) == sorted({script[1:] for _, _, script in esm}), fetched
    assert page.evaluate("""() => [...Bokeh.documents[0]._all_models.values()]
        .filter(m => m.type === 'panel.models.browser.BrowserInfo').length""") == 0
    # the sliders work from their file: the first one shows its value and its range
    assert page.get_by_role("slider").count() >= 9
