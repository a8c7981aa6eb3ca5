"""A hostile named-designs file, in a real browser: one over the size limit is refused in the
browser before it is sent (a ~750 kB file used to close the socket and kill the page), and a
deeply nested one is refused by the server with a message (it raised RecursionError)."""

import json

import pytest
from browser_support import kappa_key_is_answered

from app.ui.named_card import NAMED_FILE_LABEL
from app.headless import wait_for_render
from app.ui.named import MAX_FILE_BYTES, from_json

pytestmark = pytest.mark.browser


def test_a_file_over_the_limit_is_refused_before_it_is_sent(page, explorer_url, tmp_path):
    big = tmp_path / "<b>big<i>.json"
    big.write_bytes(b" " * 900_000)
    page.goto(explorer_url + "/")
    wait_for_render(page)
    sent = []
    page.on("websocket", lambda ws: ws.on("framesent", lambda data: sent.append(len(data))))
    page.get_by_label(NAMED_FILE_LABEL, exact=True).set_input_files(str(big))
    note = page.locator(".vr-file-note")
    note.wait_for(timeout=10_000)
    assert note.inner_text() == (f"⚠ <b>big<i>.json: 900000 bytes is more than a "
                                 f"named-designs file may be ({MAX_FILE_BYTES} bytes); "
                                 f"nothing was sent")
    assert page.locator(".vr-file-note b").count() == 0  # the name is text, not markup
    kappa_key_is_answered(page)
    assert max(sent, default=0) < 100_000  # the file never went over the socket
    assert page.console_errors == []


def test_a_deeply_nested_file_is_refused_with_a_message(page, explorer_url, tmp_path):
    nested = tmp_path / "nested.json"
    nested.write_text("[" * 5000 + "]" * 5000)
    page.goto(explorer_url + "/")
    wait_for_render(page)
    page.get_by_label(NAMED_FILE_LABEL, exact=True).set_input_files(str(nested))
    page.get_by_text("the file nests too deeply to be a vibring named-designs file").wait_for(
        timeout=10_000)
    kappa_key_is_answered(page)
    assert page.console_errors == []


@pytest.mark.parametrize("data", [b"[" * 5000 + b"]" * 5000,
                                  json.dumps({"format": "vibring-named-designs",
                                              "designs": [{"name": "x", "inputs": {
                                                  "kappa": [[[0.7]]]}}]}).encode()])
def test_from_json_turns_every_failure_into_a_message(data):
    try:
        designs, problems = from_json(data)
    except ValueError as exc:
        assert "nests too deeply" in str(exc)
    else:
        assert designs == {} and problems and "skipped" in problems[0]
