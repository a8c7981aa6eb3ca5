"""The units switch in a real browser (issue 28, "One unit system, chosen"), at 1280×800 where
the mixed units were seen: one click restates the page, the link says ``units=SI`` and a page
opened from it speaks SI, values typed are taken in the units shown, and a hostile units
value in a link is said as text."""

import urllib.parse

import pytest

from app.headless import wait_for_render
from app.ui.controls import label
from vibring_core import Design

pytestmark = pytest.mark.browser


@pytest.fixture
def small_page(chromium):
    context = chromium.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    page.console_errors = []
    page.on("console", lambda m: page.console_errors.append(m.text) if m.type == "error"
            else None)
    page.on("pageerror", lambda e: page.console_errors.append(str(e)))
    yield page
    context.close()


def _axis_label(page, name):
    return page.evaluate("(n) => Bokeh.documents[0].get_model_by_name(n).left[0].axis_label",
                         name)


def test_one_click_restates_the_page_in_si_and_the_link_keeps_it(small_page, explorer_url):
    page = small_page
    page.goto(explorer_url + "/?capacitance=1.6e-06")
    wait_for_render(page)
    k_b, c = Design.param["k_b"], Design.param["capacitance"]
    from vibring_core.units import SI

    assert page.get_by_text(label(k_b) + ":").count() == 1
    assert "mW" in page.locator(".vr-headline").first.inner_text()
    page.get_by_role("button", name="SI", exact=True).click()
    page.get_by_text(label(k_b, SI) + ":").wait_for(timeout=10_000)
    headline = page.locator(".vr-headline").first.inner_text()
    assert "mW" not in headline and " W" in headline
    assert page.get_by_label(label(c, SI), exact=True).input_value() == "1.6e-06"
    assert _axis_label(page, "plot_stiffness") == "Re k [N/m]"
    assert _axis_label(page, "plot_compliance") == "|c| [m/N]"
    checks = page.locator("#verdict").locator("xpath=..").inner_text()
    assert "N/µm" not in checks and "µF" not in checks
    page.wait_for_function("() => location.search.includes('units=SI')", timeout=5_000)
    query = urllib.parse.parse_qs(page.evaluate("() => location.search")[1:])
    assert query["units"] == ["SI"] and query["capacitance"] == ["1.6e-06"]  # values SI
    # A value typed in SI is an SI value.
    box = page.get_by_label(label(c, SI), exact=True)
    box.fill("2e-6")
    box.press("Enter")
    page.wait_for_function("() => location.search.includes('capacitance=2e-06')",
                           timeout=5_000)
    # The link opens in SI.
    page.goto(page.url)
    wait_for_render(page)
    assert page.get_by_text(label(k_b, SI) + ":").count() == 1
    assert page.get_by_label(label(c, SI), exact=True).input_value() == "2e-06"
    page.get_by_role("button", name="engineering", exact=True).click()
    page.get_by_text(label(k_b) + ":").wait_for(timeout=10_000)
    assert page.get_by_label(label(c), exact=True).input_value() == "2"
    assert page.console_errors == []


def test_a_hostile_units_value_in_a_link_is_said_as_text(small_page, explorer_url):
    page = small_page
    hostile = '<img src=x onerror="window.__owned=1">'
    page.goto(explorer_url + "/?" + urllib.parse.urlencode({"units": hostile}))
    wait_for_render(page)
    page.get_by_text("Link value units: units must be one of engineering, SI").wait_for(
        timeout=10_000)
    assert page.evaluate("() => window.__owned === undefined")
    assert page.locator("img[src=x]").count() == 0
    assert page.get_by_text(label(Design.param["k_b"]) + ":").count() == 1
