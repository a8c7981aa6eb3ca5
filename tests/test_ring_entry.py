"""The explorer's "Ring as built" entry: a ring given by its parts (typed, pasted or linked)
is evaluated in the design's driveline; its link and exports carry the parts."""

import json
import urllib.parse
from pathlib import Path

import pytest

from app.ui.explorer import Explorer
from vibring_core import Driveline, Ring, ring_spectra
from vibring_core.ring import DESIGN_INPUTS_REPLACED

from app.ui.state import RING_EDITABLE

ROOT = Path(__file__).resolve().parent.parent
#: The Table 1 ring of docs/examples (κ 0.72, k_sc 68 N/µm, Con10b links), as a link gives it.
TABLE1_RING = json.loads((ROOT / "docs" / "examples" / "table1-ring.json").read_text())["ring"]
TABLE1_LINK = {f"ring_{k}": str(v) for k, v in TABLE1_RING.items()}


def _expected(**line):
    return ring_spectra(Ring.from_dict(TABLE1_RING), Driveline(**line))


@pytest.mark.slow
def test_a_ring_link_evaluates_that_ring_and_hides_what_it_replaces():
    e = Explorer(query=TABLE1_LINK)
    assert e.state.ring == Ring.from_dict(TABLE1_RING)
    assert e.state.spectra.summary.peak_ft_db == pytest.approx(
        _expected().summary.peak_ft_db, rel=1e-12)
    hidden = [n for n in DESIGN_INPUTS_REPLACED if n in e.controls.rows
              and n not in RING_EDITABLE]
    assert hidden and not any(e.controls.rows[n].visible for n in hidden)
    # The controls the ring shares with the design stay, showing the ring's parts.
    assert all(e.controls.rows[n].visible for n in RING_EDITABLE)
    assert e.controls.widgets["kappa"].value == pytest.approx(0.72)
    assert e.controls.rows["k_b"].visible and e.controls.rows["f_in"].visible
    assert not e.design_map.card.visible and not e.sensitivity.layout.visible
    assert "It implies" in e.ring_entry.implied.object
    # The link: the parts, and none of the inputs they replace.
    query = e.state.query()
    assert {k for k in query if k.startswith("ring_")} == {f"ring_{k}" for k in
                                                            Ring.from_dict(TABLE1_RING).to_dict()}
    assert "kappa" not in query and "alpha" not in query and "beta" not in query
    again = Explorer(query={k: str(v) for k, v in query.items()})
    assert again.state.ring == e.state.ring
    # The exports are the ring's: its parts in the JSON, the report says what it is.
    exported = json.loads(e.export.spectra_json().getvalue())
    assert exported["ring"] == Ring.from_dict(TABLE1_RING).to_dict()
    assert "a ring given by its parts" in e.export.report().getvalue()


@pytest.mark.slow
def test_the_driveline_stays_live_and_a_replaced_input_is_said():
    e = Explorer(query=TABLE1_LINK)
    outcome = e.state.apply({"f_in": 20.0, "alpha": 0.5})
    assert outcome.changed == ("f_in",)
    assert "given by the ring as built" in outcome.rejected["alpha"]
    assert e.state.spectra.summary.peak_radial_force_n == pytest.approx(
        _expected(f_in=20.0).summary.peak_radial_force_n, rel=1e-12)


@pytest.mark.slow
def test_a_shared_slider_moves_the_ring_and_a_ring_is_kept_by_name():
    """With a ring as built (a calibrated prototype), κ, C, the link angle and k_bl move the
    ring's own parts; the ring is kept as a named design and loaded back as that ring."""
    e = Explorer(query=TABLE1_LINK)
    e._apply({"kappa": 0.8, "link_stiffness": 80e6})
    moved = Ring.from_dict({**TABLE1_RING, "kappa": 0.8, "link_stiffness": 80e6})
    assert e.state.ring == moved
    assert e.state.spectra.summary.peak_ft_db == pytest.approx(
        ring_spectra(moved, Driveline()).summary.peak_ft_db, rel=1e-12)
    outcome = e.state.apply({"kappa": 1.5})  # the ring's own range, said beside κ
    assert "kappa must be in [0.001, 0.999]; got 1.5" in outcome.rejected["kappa"]
    assert e.state.ring == moved
    e.save_named("prototype")
    assert e.state.named["prototype"] == moved
    e.back_to_design()
    assert "prototype" in e.named.table.object
    e.load_named("prototype")
    assert e.state.ring == moved and not e.design_map.card.visible
    from app.ui.named import from_json, to_json

    again, problems = from_json(to_json(e.state.named))
    assert again == {"prototype": moved} and not problems


@pytest.mark.slow
def test_typing_a_ring_and_going_back_to_the_design():
    e = Explorer()
    design_peak = e.state.spectra.summary.peak_ft_db
    e.evaluate_ring('{"kappa": 0.72, "k_sc": 68e6}')
    assert e.state.ring is None and "ring needs k_cage" in e.ring_entry.message.object
    e.evaluate_ring(json.dumps({"ring": TABLE1_RING}))  # a ring file's layout is taken too
    assert e.ring_entry.message.visible is False
    assert e.state.spectra.summary.peak_ft_db == pytest.approx(
        _expected().summary.peak_ft_db, rel=1e-12)
    e.back_to_design()
    assert e.state.ring is None and e.state.spectra.summary.peak_ft_db == design_peak
    assert e.controls.rows["kappa"].visible and e.design_map.card.visible
    assert not e.controls.rows["resistance"].visible  # rule tuning: no R box
    e.fill_ring()  # the design's own ring, to edit part by part
    assert Ring.from_dict(json.loads(e.ring_entry.text.value)) == e.state.design.build()[0]


@pytest.mark.slow
@pytest.mark.parametrize("query, said", [
    ({"ring_kappa": "0.72", "ring_k_sc": "x"}, "Link value 'ring_k_sc': must be a number"),
    ({**TABLE1_LINK, "ring_colour": "1"}, "ring has no part 'colour'"),
    ({"ring_kappa": "0.7", "ring_k_sc": "68e6", "ring_k_cage": "1e7", "ring_capacitance":
      "1e-6", "ring_shunt": "negative_capacitance", "ring_resistance": "100",
      "ring_negative_capacitance": "0.5e-6"}, "makes this ring unstable"),
])
def test_a_broken_ring_link_shows_the_design_and_says_why(query, said):
    e = Explorer(query=query)
    assert e.state.ring is None
    assert said in e.ring_entry.message.object and e.ring_entry.message.visible


@pytest.mark.browser
def test_a_ring_typed_in_the_browser_is_evaluated_and_linked(page, explorer_url):
    from app.headless import wait_for_render

    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.get_by_text("Ring as built", exact=True).click()
    box = page.get_by_role("textbox", name="Ring parts (JSON, SI)")
    box.wait_for(state="visible", timeout=10_000)
    box.fill(json.dumps(TABLE1_RING))
    box.blur()
    page.get_by_role("button", name="Evaluate this ring").click()
    expected = _expected().summary.peak_ft_db
    page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(timeout=10_000)
    page.wait_for_function("() => location.search.includes('ring_k_sc=')", timeout=5_000)
    query = urllib.parse.parse_qs(page.evaluate("location.search")[1:])
    assert "kappa" not in query and float(query["ring_k_sc"][0]) == 68e6
    # κ is the ring's too: its slider stays, and moves the ring's own κ.
    from app.ui.controls import label
    from vibring_core import Design

    assert page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True
                            ).is_visible()
    alpha = page.get_by_role("slider", name=label(Design.param["alpha"]), exact=True)
    assert alpha.count() == 0 or not alpha.is_visible()
    # A hostile part name is text, never markup.
    box.fill('{"kappa": 0.7, "k_sc": 1e8, "k_cage": 1e7, "<img src=x onerror=alert(1)>": 1}')
    box.blur()
    page.get_by_role("button", name="Evaluate this ring").click()
    page.get_by_text("ring has no part", exact=False).wait_for(timeout=10_000)
    assert page.locator("img[src=x]").count() == 0
    page.get_by_role("button", name="Back to the design").click()
    page.wait_for_function("() => !location.search.includes('ring_')", timeout=5_000)
    assert page.console_errors == []
