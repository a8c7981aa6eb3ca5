"""The load-frame records' dropper (``app.ui.dropper.RecordsDropper``): what the server takes
from a client, piece by piece, and what it refuses; in Chromium, a file of several pieces
over the real websocket, a hostile name shown as text, too many files refused unsent."""

from __future__ import annotations

import base64

import pytest

from app.headless import wait_for_render
from app.ui.dropper import MAX_NAME_CHARS, RecordsDropper


def pieces(name, raw, size, kind="text/csv"):
    """The messages the browser sends for a file of ``raw`` bytes in ``size``-byte pieces."""
    chunks = [raw[i:i + size] for i in range(0, len(raw), size)] or [b""]
    return [{"name": name, "type": kind, "chunk": i + 1, "total": len(chunks),
             "data": base64.b64encode(c).decode()} for i, c in enumerate(chunks)]


@pytest.fixture
def dropper():
    d = RecordsDropper(most_files=3, most_file_bytes=5000, most_bytes=8000, chunk_bytes=1024)
    d.seen = []
    d.on_files(d.seen.append)
    return d


def test_a_file_sent_in_pieces_is_held_whole_once_its_last_piece_comes(dropper):
    raw = bytes(range(256)) * 11  # 2816 bytes: 3 pieces
    messages = pieces("a.csv", raw, 1024)
    for m in messages[:-1]:
        dropper.receive(m)
    assert dropper.files == {} and dropper.seen == [] and dropper.received == 2
    dropper.receive(messages[-1])
    assert dropper.files == {"a.csv": raw} and dropper.names == ["a.csv"]
    assert dropper.seen == [{"a.csv": raw}] and dropper.refused == ""
    for m in pieces("a.csv", b"again", 1024):  # the same name again replaces it
        dropper.receive(m)
    assert dropper.files == {"a.csv": b"again"}


@pytest.mark.parametrize("message, why", [
    ({"name": "a.csv", "chunk": 2, "total": 2, "data": ""}, "out of order"),
    ({"name": "a.csv", "chunk": 1, "total": 1, "data": "***"}, "not base64"),
    ({"name": "a.csv", "chunk": 3, "total": 2, "data": ""}, "not understood"),
    ({"name": "a.csv", "chunk": True, "total": 1, "data": ""}, "not understood"),
    ({"name": "a.csv", "chunk": 1, "total": 1, "data": "A" * 10_000}, "not understood"),
    ({"name": "", "chunk": 1, "total": 1, "data": ""}, "without its name"),
    ({"name": ["a"], "chunk": 1, "total": 1, "data": ""}, "without its name"),
    ("a string", "not understood"),
    (None, "not understood"),
])
def test_a_malformed_or_out_of_order_piece_is_refused_and_nothing_is_kept(dropper, message, why):
    dropper.receive(message)
    assert dropper.files == {} and dropper.pending == {}
    assert why in dropper.refused and dropper.received == 1


def test_the_bounds_hold_whatever_the_client_sends(dropper):
    for m in pieces("big.csv", b"x" * 5001, 1024):  # one over a record's 5000 bytes
        dropper.receive(m)
    assert "big.csv" not in dropper.files and dropper.pending == {}
    assert "refused" in dropper.refused
    for name in ("a", "b"):
        for m in pieces(name, b"y" * 3900, 1024):
            dropper.receive(m)
    assert set(dropper.files) == {"a", "b"} and dropper.refused == ""
    for m in pieces("c", b"z" * 300, 1024):  # 8100 bytes in all: over 8000
        dropper.receive(m)
    assert set(dropper.files) == {"a", "b"} and "8000 bytes in all" in dropper.refused
    dropper.receive(pieces("c", b"z" * 10, 1024)[0])  # a third file fits
    dropper.receive(pieces("d", b"z", 1024)[0])  # a fourth is one too many
    assert set(dropper.files) == {"a", "b", "c"} and "3 records" in dropper.refused
    # Pieces of files never finished count too: a client cannot park bytes in the buffer.
    dropper.receive({"clear": True})
    assert dropper.files == {} and dropper.names == [] and dropper.seen[-1] == {}
    for name in ("p", "q"):  # 2 × 2048 bytes parked
        for m in pieces(name, b"w" * 4000, 1024)[:2]:
            dropper.receive(m)
    for m in pieces("r", b"w" * 4000, 1024):  # 4000 + 4096 > 8000
        dropper.receive(m)
    assert dropper.files == {} and set(dropper.pending) == {"p", "q"}
    assert dropper.refused.startswith("r: refused")
    for m in pieces("p", b"w" * 4000, 1024)[2:]:  # the parked ones may still finish
        dropper.receive(m)
    assert set(dropper.files) == {"p"} and dropper.refused == ""


def test_a_long_name_is_cut_and_kept_as_text(dropper):
    name = "<img src=x onerror=alert(1)>" + "n" * 500
    for m in pieces(name, b"1", 1024):
        dropper.receive(m)
    assert dropper.names == [name[:MAX_NAME_CHARS]]


@pytest.mark.browser
def test_files_in_chromium_pieces_a_hostile_name_and_too_many(page, explorer_url, tmp_path):
    from app.ui.measured import CHUNK_BYTES, MAX_RECORDS

    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.get_by_text("Measured data (load frame)", exact=True).click()
    chooser = page.get_by_label("Load-frame records (CSV or TDMS)", exact=True)
    chooser.wait_for(state="attached", timeout=10_000)
    # Three pieces, each under the server's 1 MB websocket message once in base64.
    big = tmp_path / "big.csv"
    big.write_bytes(b"# not a record\n" * (2 * CHUNK_BYTES // 15 + 100))
    hostile = tmp_path / "<img src=x onerror=window.__dropped=1>.csv"
    hostile.write_text("# shunt: open\n")
    chooser.set_input_files([str(big), str(hostile)])
    files = page.locator(".vr-files li")
    files.nth(1).wait_for(timeout=30_000)
    assert files.all_inner_texts() == ["big.csv", hostile.name]
    page.get_by_text("big.csv:", exact=False).first.wait_for(timeout=30_000)  # read, said
    assert page.locator("img[src=x]").count() == 0
    assert page.evaluate("() => window.__dropped === undefined")
    many = []
    for i in range(MAX_RECORDS + 1):
        many.append(tmp_path / f"r{i}.csv")
        many[-1].write_text("# x\n")
    chooser.set_input_files([str(p) for p in many])
    page.get_by_text(f"at most {MAX_RECORDS} records: nothing was sent").wait_for(timeout=5_000)
    assert files.all_inner_texts() == ["big.csv", hostile.name]
    page.locator(".vr-zone").get_by_role("button", name="Clear", exact=True).click()
    files.first.wait_for(state="detached", timeout=10_000)
    assert page.console_errors == []
