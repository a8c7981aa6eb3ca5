"""Named designs: several kept side by side, traces and a table, saved to and read from JSON."""

import json

import numpy as np
import pytest

from app.ui.explorer import Explorer
from app.ui.named import MAX_NAMED, clean_name, from_json, to_json
from app.ui.plot_view import NAMED
from vibring_core import Design, compute_spectra


@pytest.fixture
def explorer():
    return Explorer()


def test_named_designs_are_traces_and_table_rows(explorer):
    explorer.save_named("ceramic")
    explorer.controls.widgets["kappa"].value = 0.9
    explorer.save_named("crystal")
    explorer.controls.widgets["kappa"].value = 0.5
    ft = explorer.plots.sources["ft"].data
    for slot, kappa in zip(NAMED, (0.7, 0.9)):
        expected = compute_spectra(Design(kappa=kappa)).force_transmissibility_db
        np.testing.assert_allclose(ft[slot], expected, rtol=1e-6, atol=1e-5)
        assert explorer.plots.views["ft"].overlay_renderers[slot].visible
    legend = explorer.plots.legend.object
    assert "ceramic" in legend and "crystal" in legend
    table = explorer.named.table.object
    assert explorer.named.table.visible and "ceramic" in table and "crystal" in table
    here = compute_spectra(Design(kappa=0.5)).summary.peak_ft_db
    there = compute_spectra(Design(kappa=0.9)).summary.peak_ft_db
    assert f"({'+' if there >= here else '−'}{abs(there - here):.2f} dB)" in table


def test_load_and_remove_a_named_design(explorer):
    explorer.controls.widgets["kappa"].value = 0.9
    explorer.save_named("crystal")
    explorer.controls.widgets["kappa"].value = 0.5
    explorer.load_named("crystal")
    assert explorer.state.design.kappa == 0.9
    assert explorer.controls.widgets["kappa"].value == 0.9, "the slider follows"
    explorer.remove_named("crystal")
    assert explorer.state.named == {} and not explorer.named.table.visible
    assert not explorer.plots.views["ft"].overlay_renderers["n0"].visible


@pytest.mark.slow
def test_names_are_checked_and_the_count_is_capped(explorer):
    explorer.save_named("   ")
    assert explorer.state.named == {}
    assert "name must be 1 to 40 characters; got ''" in explorer.named.message.object
    explorer.save_named("")  # no name given: a default one
    assert list(explorer.state.named) == ["Design 1"]
    explorer.remove_named("Design 1")
    for i in range(MAX_NAMED + 1):
        explorer.save_named(f"d{i}")
    assert len(explorer.state.named) == MAX_NAMED
    assert f"at most {MAX_NAMED} named designs" in explorer.named.message.object
    with pytest.raises(ValueError, match=r"^name must be 1 to 40 characters; got 'x{40}…'$"):
        clean_name("x" * 41)
    assert clean_name("  two\nlines  ") == "two lines"


@pytest.mark.slow
def test_saving_over_a_kept_name_is_asked_first(explorer):
    """Issue 28 #4: saving under an existing name overwrote "k0.8 stiff" (12.75 → 15.05 dB)
    with no prompt. The Save button says so first; a second click replaces it."""
    explorer.controls.widgets["kappa"].value = 0.8
    explorer.save_named("k0.8 stiff", replace=False)
    kept = explorer.state.named["k0.8 stiff"].kappa
    explorer.controls.widgets["kappa"].value = 0.5
    explorer.save_named("k0.8 stiff", replace=False)
    assert explorer.state.named["k0.8 stiff"].kappa == kept == 0.8
    assert "is kept already: click Save again to replace it" in explorer.named.message.object
    explorer.save_named("k0.8 stiff", replace=False)
    assert explorer.state.named["k0.8 stiff"].kappa == 0.5
    assert not explorer.named.message.visible


def test_a_name_typed_and_saved_at_once_is_kept(explorer):
    """Issue 28 #4: typing a name and clicking Save at once saved nothing and said nothing:
    the box's value had not come in yet. The button reads what is typed."""
    explorer.named.name_input.value_input = "typed just now"  # the box's change not yet in
    explorer.named.save_button.clicks += 1
    assert "typed just now" in explorer.state.named


def test_a_hostile_name_is_shown_as_text(explorer):
    explorer.save_named("<img src=x onerror=alert(1)>")
    assert "<img" not in explorer.named.table.object
    assert "&lt;img src=x onerror=alert(1)&gt;" in explorer.named.table.object
    assert "<img" not in explorer.plots.legend.object


@pytest.mark.slow
def test_json_round_trip(explorer):
    explorer.controls.widgets["kappa"].value = 0.9
    explorer.save_named("crystal")
    text = to_json(explorer.state.named)
    designs, problems = from_json(text.encode())
    assert problems == [] and designs["crystal"].inputs() == Design(kappa=0.9).inputs()
    other = Explorer()
    other.read_named(text.encode())
    assert list(other.state.named) == ["crystal"]
    assert other.named.table.visible


@pytest.mark.parametrize("data,message", [
    (b"x" * 100_001, r"at most 100000 bytes; got 100001"),
    (b"not json", r"the file is not JSON"),
    (b'{"designs": []}', r"not a vibring named-designs file"),
    (b"[1, 2]", r"not a vibring named-designs file"),
])
def test_a_bad_file_is_refused_whole(data, message):
    with pytest.raises(ValueError, match=message):
        from_json(data)


def test_bad_designs_in_a_file_are_skipped_and_named():
    doc = {"format": "vibring-named-designs", "version": 1, "designs": [
        {"name": "good", "inputs": {"kappa": 0.8}},
        {"name": "bad kappa", "inputs": {"kappa": 7}},
        {"name": "nan", "inputs": {"alpha": float("nan")}},
        {"name": "", "inputs": {}},
        {"name": "unknown", "inputs": {"__class__": 1}},
        {"name": "crossed", "inputs": {"f_min": 100.0, "f_max": 10.0}},
        "not a design",
    ]}
    designs, problems = from_json(json.dumps(doc).encode())
    assert list(designs) == ["good"]
    text = "; ".join(problems)
    assert "'bad kappa' skipped: kappa must be in [0.001, 0.999]; got 7" in text
    assert "'nan' skipped: alpha must be in [0, 0.99]; got nan" in text
    assert "design 4 skipped: name must be 1 to 40 characters" in text
    assert "'unknown' skipped: unknown inputs '__class__'" in text
    assert "'crossed' skipped: f_min must be less than f_max" in text
    assert "design 7 skipped: it has no inputs" in text


def test_reading_a_file_reports_its_problems_in_the_page(explorer):
    doc = {"format": "vibring-named-designs", "version": 1,
           "designs": [{"name": "bad", "inputs": {"kappa": 2}}]}
    explorer.read_named(json.dumps(doc).encode())
    assert "&#x27;bad&#x27;" not in explorer.named.message.object
    assert "'bad' skipped: kappa must be in" in explorer.named.message.object
    explorer.read_named(b"garbage")
    assert "the file is not JSON" in explorer.named.message.object


def test_an_older_files_stale_circuit_values_are_dropped_with_a_note():
    """A value the design's circuit and tuning do not use is not part of it: dropped, said,
    and only for a design that is kept."""
    doc = {"format": "vibring-named-designs", "version": 1, "designs": [
        {"name": "stale", "inputs": {"kappa": 0.8, "resistance": 61.1751}},
        {"name": "bad", "inputs": {"kappa": 7, "resistance": 5.0}}]}
    designs, problems = from_json(json.dumps(doc).encode())
    assert list(designs) == ["stale"] and designs["stale"].resistance is None
    assert problems == ["'stale': resistance dropped (its circuit and tuning do not use it)",
                        "'bad' skipped: kappa must be in [0.001, 0.999]; got 7"]


def test_named_designs_compare_their_inputs_and_parts(explorer):
    """Issue 28: named designs side by side by their *inputs* (not only results) and parts
    as built, only where they differ, carried into the report with a version and date."""
    import datetime
    import re

    explorer.save_named("ceramic")  # κ 0.7, the resistor at R_L^max
    explorer.controls.widgets["kappa"].value = 0.9
    explorer.controls.widgets["link_stiffness"].value = "200"  # k_bl 200 N/µm
    explorer.save_named("crystal <linked>")
    explorer.controls.widgets["kappa"].value = 0.8
    table = explorer.named.table.object
    inputs = table[table.index('id="named-inputs"'):]
    rows = {m.group(1): m.group(2) for m in re.finditer(
        r"<tr><td><b>([^<]+)</b></td>(.*?)</tr>", inputs)}
    assert "κ" in rows and "k_bl" in rows and "α" not in rows  # only what differs
    assert re.findall(r"<td>(?:<b>)?([^<]+)", rows["κ"]) == ["0.8", "0.7", "0.9"]
    assert "none" in rows["k_bl"] and "200 N/µm" in rows["k_bl"]
    assert "k_sc (as built)" in rows  # the links change the stack's stiffness as built
    assert "crystal &lt;linked&gt;" in table and "<linked>" not in table
    report = explorer.export.report().getvalue()
    assert 'break-before: page' in report and 'id="named-inputs"' in report
    today = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
    assert re.search(rf"vibring \d+\.\d+\.\d+\S* · {today} \(UTC\)", report)
