"""A live page builds what is below the fold after its first paint (issue 26: a lighter page).

``Explorer(defer=True)`` (a session's page, :func:`app.ui.explorer.create_app`) builds the
first cards of controls, headline, checks and the first plot before the page's first byte;
the design map, the sensitivities, the Tolerances, Find best and front cards and the exports
are built by ``show_rest`` (the page's report of its first paint), and the other cards of
controls (made with the first) and the other four plots join the page then.
What they show must be what an explorer built whole shows: the same design, units, ring
and link settings.
"""

import numpy as np
import pytest

from vibring_core.ring import Ring

pytestmark = pytest.mark.slow  # each test builds explorers (~0.5 s each)

#: What a deferred explorer does not have before ``show_rest``.
BELOW_THE_FOLD = ("design_map", "sensitivity", "tolerances", "find_best", "front_card",
                  "export")


def _explorer(query=None, defer=True):
    from app.ui.explorer import Explorer

    return Explorer(query=query, defer=defer)


def _plot_cells(explorer):
    """The five plots' cells of the page's layout: the figure each holds, or ``None``."""
    from bokeh.models import Plot

    out = [cell.objects[0].object if cell.objects else None
           for cell in explorer.plots._later.values()]
    return out, [o for o in explorer.plots._cells if hasattr(o, "object")
                 and isinstance(o.object, Plot)]


def test_a_deferred_page_builds_the_rest_only_when_shown():
    e = _explorer()
    assert not e.rest_built
    for name in BELOW_THE_FOLD:
        assert not hasattr(e, name), name
    later, first = _plot_cells(e)
    assert [p.name for p in (f.object for f in first)] == ["plot_ft"]
    assert list(e.plots.views) == ["ft"]  # the others' figures are not even built yet
    assert later == [None] * 4  # the four other plots' cells hold their place, empty
    assert e._yield_cell.objects == [] and e._under.objects == [] and e._rest.objects == []
    e.show_rest()
    assert e.rest_built
    later, _ = _plot_cells(e)
    assert [f.name for f in later] == ["plot_compliance", "plot_loss", "plot_power",
                                       "plot_stiffness"]
    assert e._yield_cell.objects == [e.tolerances.yield_line]
    assert e._under.objects and e._rest.objects
    e.show_rest()  # once
    assert [f.name for f in _plot_cells(e)[0]] == [f.name for f in later]


def test_the_first_paint_holds_the_first_cards_of_controls_and_the_rest_follows():
    from app.ui.explorer import FIRST_PAINT_CARDS

    e = _explorer()
    first, later = e.controls.cards[:FIRST_PAINT_CARDS], e.controls.cards[FIRST_PAINT_CARDS:]
    assert [c.title for c in later] == ["Driveline", "Ratings", "Frequency grid"]
    sidebar = e.sidebar()
    assert all(any(c is o for o in sidebar) for c in first)
    assert not any(c is o for c in later for o in sidebar)
    e.show_rest()
    assert [o for o in e._rest.objects[:len(later)]] == later  # first below the fold


def test_a_links_refused_value_in_a_later_card_is_said_there_when_it_comes():
    e = _explorer({"k_b": "bad<b>"})
    card = next(c for c in e.controls.cards if c.title == "Driveline")
    line = e.controls.errors["k_b"]
    assert line.visible and "bad&lt;b&gt;" in line.object and "<b>" not in line.object
    assert any(o is line for o in card.objects)
    e.show_rest()
    assert any(o is card for o in e._rest.objects)


def test_a_design_moved_before_the_rest_is_built_is_the_one_it_shows():
    e, whole = _explorer(), _explorer(defer=False)
    for one in (e, whole):
        one.pin()
        one.controls.widgets["kappa"].value = 0.85
    e.show_rest()
    assert e.state.design.inputs() == whole.state.design.inputs()
    assert e.state.design.kappa == 0.85
    assert e.design_map.view.design_source.data == whole.design_map.view.design_source.data
    assert e.tolerances._design is e.state.design and e.find_best._design is e.state.design
    assert whole.tolerances._design is whole.state.design
    # The plots built after the move show it, and the pinned reference, as a whole page's.
    for key, source in whole.plots.sources.items():
        for column, values in source.data.items():
            np.testing.assert_array_equal(e.plots.sources[key].data[column], values,
                                          err_msg=f"{key}.{column}")
        renderers = e.plots.views[key].overlay_renderers
        assert "ref" in renderers and renderers["ref"].visible, key


def test_a_links_map_settings_and_units_reach_the_rest_when_it_is_built():
    query = {"map_x": ["beta"], "map_xr": ["0.6:0.95"], "units": ["SI"], "map_y": ["bad<b>"]}
    e = _explorer(query)
    e.show_rest()
    whole = _explorer(query, defer=False)
    assert e.design_map.settings.query() == whole.design_map.settings.query()
    assert e.design_map.settings.x == "beta"
    assert e.design_map.settings.x_range == pytest.approx((0.6, 0.95))
    # The refused value is said beside the map's control, escaped, as in a whole explorer
    # (the SI switch of the link no longer clears it: it did, at e3a355c, in both).
    said = e.design_map.message
    assert said.visible and said.object == whole.design_map.message.object
    assert "bad<b>" not in said.object and "bad&lt;b&gt;" in said.object
    assert e.tolerances.units is whole.tolerances.units
    assert e.tolerances.units.name == "SI"


def test_a_ring_link_puts_the_design_s_analyses_away_when_they_come():
    ring = _explorer(defer=False).state.design.build()[0]
    assert isinstance(ring, Ring)
    e = _explorer()
    e.state.set_ring(ring)
    e.show_ring_mode()
    e.show_rest()
    assert not e.design_map.card.visible and not e.tolerances.card.visible
    assert not e.sensitivity.layout.visible
