"""The design inputs' slider (``app.ui.slider.NumberSlider``): one component a slider, what it
sends the server and what the server answers, in Python and in Chromium."""

from __future__ import annotations

import urllib.parse

import pytest

from app.headless import wait_for_render
from app.ui.controls import label
from app.ui.slider import MAX_TYPED_CHARS, NumberSlider
from vibring_core import Design, compute_spectra


class Said:
    def __init__(self, data):
        self.data = data


def test_text_typed_in_the_box_reaches_the_callbacks_bounded_and_nothing_else_does():
    slider = NumberSlider(label="κ", start=0.05, end=0.99, step=0.01, value=0.7)
    got = []
    slider.on_typed(got.append)
    slider.receive(Said({"typed": "abc"}))
    slider.receive(Said({"typed": "9" * 10_000}))
    for hostile in (Said("abc"), Said(["typed"]), Said({"typed": 5}), Said({"other": "x"}),
                    Said(None)):
        slider.receive(hostile)
    assert got == ["abc", "9" * MAX_TYPED_CHARS]
    assert slider.value == 0.7


def test_a_slider_is_one_component_of_two_models():
    from bokeh.document import Document

    slider = NumberSlider(label="κ", start=0.05, end=0.99, step=0.01, value=0.7,
                          description="help")
    from bokeh.models.css import StyleSheet

    model = slider.get_root(Document())
    own = [m for m in model.references() if not isinstance(m, StyleSheet)]  # (the page's,
    assert len(own) == 2, [type(m).__name__ for m in own]  # shared by every component)


@pytest.fixture
def explorer():
    from app.ui.explorer import Explorer

    return Explorer()


def test_text_that_is_no_number_is_refused_beside_the_slider_and_the_design_stays(explorer):
    before = explorer.state.design.kappa
    slider = explorer.controls.widgets["kappa"]
    slider.receive(Said({"typed": "<b>abc</b>"}))
    message = explorer.controls.errors["kappa"]
    assert message.visible
    assert "kappa must be a number in [0.001, 0.999]; got '&lt;b&gt;abc&lt;/b&gt;'" in \
        message.object
    assert explorer.state.design.kappa == before
    slider.receive(Said({"typed": ""}))
    assert "kappa needs a value in [0.001, 0.999]" in message.object
    slider.value = 0.75  # the next good value clears it
    assert explorer.state.design.kappa == 0.75 and not message.visible


def test_a_typed_value_beyond_the_slider_s_span_within_the_design_s_range_is_taken(explorer):
    slider = explorer.controls.widgets["kappa"]
    assert slider.end < 0.995 <= Design.param["kappa"].bounds[1]
    slider.value = 0.995
    assert explorer.state.design.kappa == 0.995


def test_the_slider_speaks_the_page_s_units(explorer):
    slider = explorer.controls.widgets["k_b"]
    assert slider.label == label(Design.param["k_b"]) and "N/µm" in slider.label
    explorer.set_units("SI")
    assert "[N/m]" in slider.label and "[N/m]" in slider.description
    assert slider.value == pytest.approx(explorer.state.design.k_b)


# -- in Chromium -------------------------------------------------------------------------------
def _open(page, url, query=None):
    page.goto(f"{url}/?{urllib.parse.urlencode(query or {})}")
    wait_for_render(page)


def test_typed_values_and_keys_in_chromium(page, explorer_url):
    """The box takes a number beyond the slider's span (the design's range allows it), the
    range's arrow keys step it, and typed markup is refused as text, never as HTML or TeX."""
    _open(page, explorer_url)
    name = label(Design.param["kappa"])
    box = page.get_by_role("textbox", name=name, exact=True)
    box.fill("0.995")
    box.press("Enter")
    expected = compute_spectra(Design(kappa=0.995)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    page.wait_for_function("() => location.search.includes('kappa=0.995')", timeout=5_000)
    assert box.input_value() == "0.995"
    hostile = '<img src=x onerror="window.__typed=1">'
    box.fill(hostile)
    box.press("Enter")
    page.get_by_text("kappa must be a number in [0.001, 0.999]; got").wait_for(timeout=10_000)
    assert page.evaluate("() => window.__typed === undefined")
    assert page.locator("img[src=x]").count() == 0
    box.fill("$$x^2$$")  # TeX is shown as typed, never typeset (and no MathJax is loaded)
    box.press("Enter")
    page.get_by_text("got '$$x^2$$'", exact=False).wait_for(timeout=10_000)
    assert page.evaluate("() => typeof window.MathJax === 'undefined'")
    range_ = page.get_by_role("slider", name=name, exact=True)
    range_.focus()
    page.keyboard.press("ArrowLeft")  # from the thumb's place (the span's end): 0.98
    expected = compute_spectra(Design(kappa=0.98)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    assert box.input_value() == "0.98"
    assert range_.get_attribute("aria-valuenow") == "0.98"
    assert page.get_by_text("kappa must be a number").count() == 0, "the message went"
    assert page.console_errors == []
