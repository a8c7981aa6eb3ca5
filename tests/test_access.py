"""Phone layout, screen readers and keyboard, in real headless Chromium."""

import re

import pytest

from app.ui.controls import COLLAPSED, description, label
from app.headless import wait_for_render
from app.ui.series import PLOTS, text_alternative
from app.ui.viewport import NARROW_PX
from vibring_core import Design, compute_spectra

pytestmark = pytest.mark.browser

SLIDERS = [n for n, p in Design.input_parameters().items() if p.spec.control == "slider"]
#: Boxes and menus a default page shows: not the hand-tuned circuit's values (hidden until
#: manual tuning) nor the ratings (their card starts collapsed).
HIDDEN = {n for values in Design.MANUAL_VALUES.values() for n in values}
SHOWN = [n for n, p in Design.input_parameters().items() if p.spec.control != "slider"
         and n not in HIDDEN and p.spec.group not in COLLAPSED]


@pytest.fixture
def phone(chromium, explorer_url):
    """A 390×844 phone (touch, device-width viewport), as in the issue."""
    context = chromium.new_context(viewport={"width": 390, "height": 844}, is_mobile=True,
                                   has_touch=True)
    pg = context.new_page()
    pg.console_errors = []
    pg.on("pageerror", lambda e: pg.console_errors.append(str(e)))
    yield pg
    context.close()


def _box(page, selector):
    return page.locator(selector).bounding_box()


def _plot_box(page, name):
    return page.evaluate(
        """(name) => { const m = Bokeh.documents[0].get_model_by_name(name);
          const v = Bokeh.index.find_one(m);  // the figure's view
          const b = v.el.getBoundingClientRect();
          return {x: b.left, y: b.top, width: b.width, height: b.height} }""", name)


def test_a_phone_gets_one_column_with_the_headline_first(phone, explorer_url):
    phone.goto(explorer_url + "/")
    wait_for_render(phone)
    assert NARROW_PX > 390
    viewport = phone.evaluate("() => document.querySelector('meta[name=viewport]').content")
    assert "width=device-width" in viewport
    # The plots are stacked, one per row (they re-lay out once the width is known).
    phone.wait_for_function(
        """() => { const v = (n) => Bokeh.index.find_one(
                     Bokeh.documents[0].get_model_by_name(n)).el.getBoundingClientRect();
                   return v('plot_compliance').top >= v('plot_ft').bottom - 1 }""",
        timeout=10_000)
    phone.wait_for_timeout(300)
    ft, compliance = _plot_box(phone, "plot_ft"), _plot_box(phone, "plot_compliance")
    assert compliance["y"] >= ft["y"] + ft["height"] - 1
    assert ft["width"] >= 300, ft  # a plot uses the phone's width, not a sliver of it
    # Nothing wider than the screen; the sidebar starts collapsed, the headline readable.
    assert phone.evaluate("() => document.getElementById('main').scrollWidth") <= 390
    assert "show" not in phone.locator("#sidebar").get_attribute("class").split()
    peak = _box(phone, "#peak-ft")
    assert 0 <= peak["x"] and peak["x"] + peak["width"] <= 390 and peak["y"] < 844
    size = phone.evaluate("() => parseFloat(getComputedStyle(document.querySelector("
                          "'#header .title')).fontSize)")
    title = _box(phone, "#header .title")
    assert title["x"] + title["width"] <= 390, (size, title)
    # The toggle opens the controls; they work.
    phone.locator("#sidebar-toggle").click()
    phone.wait_for_function("() => document.getElementById('sidebar').classList"
                            ".contains('show')", timeout=5_000)
    handle = phone.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    handle.focus()
    phone.keyboard.press("ArrowRight")
    expected = compute_spectra(Design(kappa=0.71)).summary.peak_ft_db
    phone.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    assert phone.console_errors == []


def test_a_desktop_keeps_two_plots_a_row(page, explorer_url):
    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.wait_for_timeout(300)
    # the design map beside plot (a), then (b) beside (c)
    for left, right in (("plot_ft", "plot_map"), ("plot_compliance", "plot_loss")):
        a, b = _plot_box(page, left), _plot_box(page, right)
        assert abs(b["y"] - a["y"]) < 2 and b["x"] > a["x"] + a["width"] - 2, (left, right)
    assert "show" in page.locator("#sidebar").get_attribute("class").split()


def test_screen_readers_get_names_values_help_and_plot_descriptions(page, explorer_url):
    page.goto(explorer_url + "/?deflection_ratio=0.002")
    wait_for_render(page)
    page.locator("[data-vibring-label]").nth(len(SLIDERS) - 1).wait_for(state="attached")
    tree = page.locator("body").aria_snapshot()
    for name in SLIDERS:
        text = label(Design.param[name])
        assert f'slider "{text}"' in tree, text
        assert f'textbox "{text}"' in tree, text  # the typed-value box is named too
    for name in SHOWN:
        p = Design.param[name]
        role = "combobox" if p.spec.control == "select" else "textbox"
        assert f'{role} "{label(p)}"' in tree, name
    assert "button \"Read named designs (.json)\"" in tree
    # No unnamed control is left (the spinners' arrow buttons are hidden from the tree).
    assert not re.search(r"^\s*- (button|textbox|slider)\s*(:|$)", tree, re.M), tree
    for spec in PLOTS:
        assert text_alternative(spec) in tree
    # The handle's numbers in full, not rounded to one decimal (x/a read 0.0 / 0.0 / 0.0).
    xa = page.get_by_role("slider", name=label(Design.param["deflection_ratio"]), exact=True)
    low, high = Design.param["deflection_ratio"].softbounds
    assert float(xa.get_attribute("aria-valuenow")) == pytest.approx(0.002, rel=1e-9)
    assert float(xa.get_attribute("aria-valuemin")) == pytest.approx(low, rel=1e-9)
    assert float(xa.get_attribute("aria-valuemax")) == pytest.approx(high, rel=1e-9)
    xa.focus()
    page.keyboard.press("ArrowRight")
    page.wait_for_function("(h) => h.getAttribute('aria-valuenow') !== '0.002'",
                           arg=xa.element_handle(), timeout=5_000)
    now = float(xa.get_attribute("aria-valuenow"))
    assert now == pytest.approx(0.002 + Design.param["deflection_ratio"].step, rel=1e-6)
    # Issue 28 #14: screen readers got "0.7000000000000001" after steps of 0.01.
    kappa = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    kappa.focus()
    for key in ("ArrowRight", "ArrowLeft"):  # 0.70 → 0.71 → 0.70: float sums
        page.keyboard.press(key)
    page.wait_for_timeout(300)
    for handle in page.get_by_role("slider").all():
        text = handle.get_attribute("aria-valuenow")
        assert text is not None and len(text.replace("-", "").replace(".", "")) <= 13, text
    assert kappa.get_attribute("aria-valuenow") == "0.7"
    # The help is the control's description, and shows on keyboard focus too.
    kappa = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    assert kappa.get_attribute("aria-description") == description(Design.param["kappa"])
    box = page.get_by_role("textbox", name=label(Design.param["kappa"]), exact=True)
    box.focus()
    page.get_by_text(Design.param["kappa"].doc).first.wait_for(state="visible", timeout=5_000)


def test_each_slider_costs_two_tab_stops(page, explorer_url):
    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.locator("[data-vibring-label]").nth(len(SLIDERS) - 1).wait_for(state="attached")
    active = """() => { let e = document.activeElement;
      while (e && e.shadowRoot && e.shadowRoot.activeElement) e = e.shadowRoot.activeElement;
      return e ? (e.getAttribute('aria-label') || e.textContent || '').trim() : '' }"""
    # From the top of the page to the presets: the header, two stops a slider, one a box.
    stops = 0
    while page.evaluate(active) != "Report case 1 (κ sweep)":
        page.keyboard.press("Tab")
        stops += 1
        assert stops < 40, page.evaluate(active)
    # the header (toggle, title), the units switch (two buttons), two a slider, one a box or
    # menu, one a collapsed card (the ratings; the ring as built, measured data, design map,
    # tolerances, find-the-best and trade-off front cards).
    assert stops == 2 + 2 + 2 * len(SLIDERS) + len(SHOWN) + len(COLLAPSED) + 6 + 1
    # From a slider's box: its handle (no arrow buttons between), then the next box.
    box = page.get_by_role("textbox", name=label(Design.param["alpha"]), exact=True)
    box.focus()
    page.keyboard.press("Tab")
    assert page.evaluate(active) == label(Design.param["alpha"])  # the handle, no arrows
    page.keyboard.press("Tab")
    assert page.evaluate(active) == label(Design.param["link_angle"])  # the next box


def test_a_tap_on_the_map_moves_the_design_on_a_phone(phone, explorer_url):
    """Issue 28 #7: at 390×844 (touch) a tap on the map did nothing, only the hover showed.
    The phone layout re-parented the plots, and Panel's clean-up of their old rows cleared the
    map figure's Python callbacks; the plots now wrap in place instead of moving."""
    phone.goto(explorer_url + "/")
    wait_for_render(phone)
    phone.wait_for_function(
        """() => { const v = (n) => Bokeh.index.find_one(
                     Bokeh.documents[0].get_model_by_name(n)).el.getBoundingClientRect();
                   return v('plot_map').top >= v('plot_ft').bottom - 1 }""", timeout=10_000)
    phone.evaluate("() => Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name("
                   "'plot_map')).canvas_view.el.scrollIntoView()")
    phone.wait_for_timeout(300)
    x, y = phone.evaluate("""([x, y]) => {
      const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('plot_map'));
      const r = v.canvas_view.el.getBoundingClientRect();
      return [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y)] }""",
                          [0.5, 0.4])
    phone.touchscreen.tap(x, y)
    expected = compute_spectra(Design(kappa=0.5, alpha=0.4)).summary.peak_ft_db
    phone.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    marker = phone.evaluate("() => Bokeh.documents[0].get_model_by_name("
                            "'source_map_design').data.x[0]")
    assert marker == pytest.approx(0.5)
    assert phone.console_errors == []


def test_the_help_does_not_linger_over_the_plots(laptop_page, explorer_url):
    """Issue 28 #9 (1280×800): after a drag of κ the help stayed while the slider had focus,
    over plot (a)'s title and legend. A mouse's focus shows no help; keyboard focus shows it
    until the first key that works the control."""
    page = laptop_page
    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.locator("[data-vibring-label]").nth(len(SLIDERS) - 1).wait_for(state="attached")
    help_text = page.get_by_text(Design.param["kappa"].doc).first
    handle = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    box = handle.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 30, box["y"] + box["height"] / 2, steps=5)
    page.mouse.up()
    page.mouse.move(700, 500)  # off the control, over plot (c)
    page.wait_for_timeout(500)
    assert not help_text.is_visible()  # it stayed before: the slider kept focus
    # Keyboard: Tab to the handle from its value box shows the help; an arrow key hides it.
    value_box = page.get_by_role("textbox", name=label(Design.param["kappa"]), exact=True)
    value_box.focus()
    page.keyboard.press("Tab")
    help_text.wait_for(state="visible", timeout=5_000)
    page.keyboard.press("ArrowRight")
    help_text.wait_for(state="hidden", timeout=5_000)


def test_a_slider_s_value_box_shows_its_focus(laptop_page, explorer_url):
    """Issue 28 #14: the slider value boxes showed no focus ring (no border, no outline)."""
    page = laptop_page
    page.goto(explorer_url + "/")
    wait_for_render(page)
    box = page.get_by_role("textbox", name=label(Design.param["alpha"]), exact=True)
    ring = "e => { const c = getComputedStyle(e); return [c.outlineStyle, c.outlineWidth] }"
    assert box.evaluate(ring)[0] == "none"  # unfocused: no ring
    box.focus()
    style, width = box.evaluate(ring)
    assert style == "solid" and float(width.rstrip("px")) >= 2.0, (style, width)
