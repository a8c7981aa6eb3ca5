"""The explorer's decisions under uncertainty without a browser: the trade-off front card,
the Sobol bars beside the tornado, "Find the best design" under the tolerances."""

from __future__ import annotations

import pytest

from app.ui.explorer import Explorer
from app.ui.find_best import ROBUST_NAME

#: A stack that can be built (realisable_stack passes), as tests/test_decisions.py.
LESSON3_LINK = {"capacitance": "6.5e-7"}


@pytest.mark.slow
def test_the_front_card_draws_the_front_and_a_click_loads_a_design():
    e = Explorer(query=LESSON3_LINK)
    card = e.front_card
    card.run()
    fr = card.result
    assert fr is not None and len(fr) >= 100
    data = card.source.data
    assert len(data["x"]) == len(fr) and "every check passes" in data["text"][0]
    assert card.current.data["x"] == [pytest.approx(e.state.spectra.summary.peak_ft_db)]
    assert "designs on the front" in card.caption.object
    # A click near the front's first point loads that design's κ, α, β.
    card.pick_nearest(data["x"][0], data["y"][0])
    for name in fr.free:
        assert getattr(e.state.design, name) == pytest.approx(fr.inputs[name][0], rel=1e-9)
    assert e.state.spectra.summary.peak_ft_db == pytest.approx(fr.values["peak_ft_db"][0],
                                                              abs=0.02)
    # A free input moving keeps the front; a fixed one recomputes it.
    e._apply({"alpha": 0.25})
    assert card.result is fr
    e._apply({"k_b": 2e8})
    assert card.result is not fr and card.result.base["k_b"] == 2e8


@pytest.mark.slow
def test_the_front_card_says_what_it_cannot_do():
    e = Explorer()
    e.front_card.y.value = "peak_ft_db"
    e.front_card.run()
    assert "choose two different objectives" in e.front_card.message.object


@pytest.mark.slow
def test_sobol_bars_follow_the_tolerances():
    pytest.importorskip("SALib")
    e = Explorer(query=LESSON3_LINK)
    e.tolerances.widths["kappa"].value = 2.0
    e.tolerances.widths["capacitance"].value = 5.0
    e.tolerances.show.value = True
    assert e.sensitivity.spreads == {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)}
    sobol = e.sensitivity.sobol
    assert sobol is not None and sobol.layout.visible
    assert "variance comes from" in sobol.sentence.object
    assert set(sobol.source.data["label"]) == {"κ", "C"}
    e.tolerances.show.value = False
    assert not sobol.layout.visible


@pytest.mark.slow
def test_find_the_best_under_these_tolerances_loads_the_robust_optimum():
    e = Explorer(query=LESSON3_LINK)
    e.find_best.robust.value = True
    e.find_best.run(e.state.design)
    assert "tolerances: set at least one spread" in e.find_best.message.object
    e.tolerances.widths["kappa"].value = 2.0
    e.tolerances.widths["capacitance"].value = 5.0
    e.find_best.run(e.state.design)
    both = e.find_best.result
    text = e.find_best.result_text.object
    assert "nominal optimum" in text and "robust optimum" in text
    assert both["robust_optimum"]["yield_sound"] >= both["nominal"]["yield_sound"] + 0.5
    assert ROBUST_NAME in e.state.named
    assert e.state.design.kappa == pytest.approx(both["robust_optimum"]["inputs"]["kappa"])
