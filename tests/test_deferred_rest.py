"""A live page builds what is below the fold after its first paint (issue 26: a lighter page).

``Explorer(defer=True)`` (a session's page, :func:`app.ui.page.create_app`) builds the
first cards of controls, headline, checks and the first plot before the page's first byte;
the design map, the sensitivities, the Tolerances, Find best and front cards and the exports
are built by ``show_rest`` (the page's report of its first paint), and the other cards of
controls (made with the first) and the other four plots join the page then.
What they show must be what an explorer built whole shows: the same design, units, ring
and link settings.
"""

import time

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
    from app.ui.layout import FIRST_PAINT_CARDS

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


def test_the_link_written_before_the_rest_is_built_keeps_the_links_map_settings():
    """A slider moved before the rest has arrived writes the page's URL (250 ms later): it
    holds the link's map settings, and writing it does not build the rest (it did, in one
    piece: 0.1-0.5 s of the server's loop on a loaded room, at c0993a7)."""
    from types import SimpleNamespace
    from urllib.parse import parse_qs

    query = {"map_x": ["beta"], "map_xr": ["0.6:0.95"], "map_metric": ["power_max_mw"]}
    e = _explorer(query)
    e.controls.widgets["kappa"].value = 0.85
    location = SimpleNamespace(search="")
    e._write_url(location)
    assert not e.rest_built and not hasattr(e, "design_map")
    written = parse_qs(location.search[1:])
    assert written["kappa"] == ["0.85"]
    assert written["map_x"] == ["beta"] and written["map_xr"] == ["0.6:0.95"]
    e.show_rest()
    after = SimpleNamespace(search="")
    e._write_url(after)
    assert parse_qs(after.search[1:]) == written  # the map built from the same settings
    e.design_map.settings.change(x="k_b")  # and the link follows the map's own changes
    e._write_url(after)
    assert parse_qs(after.search[1:])["map_x"] == ["k_b"]


def test_a_ring_link_puts_the_design_s_analyses_away_when_they_come():
    ring = _explorer(defer=False).state.design.build()[0]
    assert isinstance(ring, Ring)
    e = _explorer()
    e.state.set_ring(ring)
    e.show_ring_mode()
    e.show_rest()
    assert not e.design_map.card.visible and not e.tolerances.card.visible
    assert not e.sensitivity.layout.visible


def _live_doc(session_docs):
    """One session's document (``tests/conftest.py``: ``session_docs``): ``(doc, context,
    later)``, ``later`` the steps it scheduled, ``(doc, callback, ms)``."""
    _, session, later = session_docs
    doc, context = session()
    return doc, context, later


def test_a_live_page_builds_the_rest_a_step_at_a_time_with_the_loop_free_between(session_docs):
    """In a session the rest is built and sent a step at a time (built in one piece it held
    the server ~0.4-0.9 s at every join, and the process's other users waited), each step
    followed by a pause of the server's loop at least as long as the step; the page it makes
    is the one built at once."""
    from panel.io.state import set_curdoc

    from app.ui.steps import PAUSE_MS

    whole = _explorer()
    whole.show_rest()
    doc, _, later = _live_doc(session_docs)
    e = _explorer()
    with set_curdoc(doc):
        e.show_rest()
        steps = 1
        assert not e.rest_built and e._rest.objects == []  # one step done, the others later
        while later:
            _, callback, ms = later.pop()
            assert ms >= PAUSE_MS
            assert not later
            callback()
            steps += 1
        e.show_rest()  # once
    assert not later
    assert steps >= 8, steps
    assert e.rest_built
    assert [type(o).__name__ for o in e._rest.objects] == [
        type(o).__name__ for o in whole._rest.objects]
    assert [f.name for f in _plot_cells(e)[0]] == [f.name for f in _plot_cells(whole)[0]]
    assert e._under.objects == list(e._main_rest)
    assert e.plots._beside_cell.objects and e.plots._extra_row.objects


def test_a_page_closed_while_its_rest_is_built_stops_building_it(session_docs, monkeypatch):
    from panel.io.state import set_curdoc

    doc, context, later = _live_doc(session_docs)
    e = _explorer()
    with set_curdoc(doc):
        e.show_rest()
        later.pop()[1]()  # a second step
        _, callback, _ = later.pop()
        monkeypatch.setattr(type(context), "destroyed", property(lambda self: True))
        callback()  # the page has gone: nothing more is built or scheduled
    assert not later and not e.rest_built and e._rest.objects == []


def test_a_step_that_comes_due_late_waits_for_a_quiet_moment(session_docs, monkeypatch):
    """A step whose callback runs late (the server's loop was busy with other sessions'
    updates) does not run then: it waits again, and runs once the wait is long enough."""
    from panel.io.state import set_curdoc

    from app.ui import steps

    doc, _, later = _live_doc(session_docs)
    e = _explorer()
    with set_curdoc(doc):
        e.show_rest()
        done = e._rest_steps_done
        _, callback, ms = later.pop()
        time.sleep((ms + 3 * steps.BUSY_MS) / 1e3)
        callback()  # late: put off
        assert e._rest_steps_done == done and len(later) == 1
        monkeypatch.setattr(steps, "MAX_WAIT_MS", 0.0)
        _, callback, ms = later.pop()
        time.sleep((ms + 3 * steps.BUSY_MS) / 1e3)
        callback()  # late again, but it has waited its most: it runs
        assert e._rest_steps_done == done + 1 and len(later) == 1
