"""Helpers for the real-browser tests: skip without Chromium, unless CI requires it."""

import os

import pytest

from app.headless import chromium_path

REQUIRE = os.environ.get("VIBRING_REQUIRE_BROWSER", "") not in ("", "0")


def require_chromium():
    path = chromium_path()
    if os.path.exists(path):
        return
    if REQUIRE:
        pytest.fail(f"VIBRING_REQUIRE_BROWSER is set but Chromium is missing at {path}")
    pytest.skip(f"Chromium not found at {path} (set VIBRING_CHROMIUM)")


def set_box(page, name: str, value):
    """Set the value of design input ``name``'s number box in the browser's model: the change
    travels the websocket protocol exactly as typing (or a hostile client) sends it. A slider's
    box is a Spinner model (in the order of declaration), a number box a TextInput (found by
    its label). Returns whether the box was found."""
    from app.ui.controls import label
    from vibring_core import Design

    params = Design.input_parameters()
    if params[name].spec.control == "box":
        return page.evaluate(
            """([title, value]) => {
              const box = [...Bokeh.documents[0].all_models].find(
                m => m.type === 'panel.models.widgets.TextInput' && m.title === title);
              box.value = value;
              return true
            }""", [label(params[name]), str(value)])
    return page.evaluate(
        """([title, value]) => {
          const sliders = [...Bokeh.documents[0].all_models].filter(
            m => m.label === title && m.step !== undefined);  // the slider's data model
          if (sliders.length !== 1) return false
          sliders[0].value = value;
          return true
        }""", [label(params[name]), value])


def kappa_key_is_answered(page, timeout_ms: int = 15_000) -> None:
    """The page still has its server: a → key on the κ slider (0.70 → 0.71) is answered with
    the headline's peak FT of κ 0.71, within ``timeout_ms``."""
    from app.ui.controls import label
    from vibring_core import Design, compute_spectra

    handle = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    handle.focus()
    page.keyboard.press("ArrowRight")
    expected = compute_spectra(Design(kappa=0.71)).summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(
        timeout=timeout_ms)
