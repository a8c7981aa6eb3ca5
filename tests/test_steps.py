"""The sessions of a process build their rests one at a time (``app.ui.steps``): a page
that joins while another's steps run waits its turn; a page that closes, or whose step
fails, hands the turn on."""

from __future__ import annotations

import threading

import pytest


def _close(doc, context, monkeypatch):
    """The session's close as the server makes it: destroyed, then its document's
    ``on_session_destroyed`` callbacks (its scheduled callbacks are dropped with it)."""
    monkeypatch.setattr(context, "_session", type("S", (), {"destroyed": True})())
    for callback in list(doc.session_destroyed_callbacks):
        callback(context)


def _steps(name, n, done, fail_at=None):
    for i in range(n):
        if i == fail_at:
            raise RuntimeError(f"{name} step {i} failed")
        done.append((name, i))
        yield True


def test_a_page_that_joins_while_another_builds_waits_its_turn(session_docs):
    steps, session, later = session_docs
    (a, _), (b, _) = session(), session()
    done = []
    steps.run_in_steps(a, _steps("a", 3, done))
    steps.run_in_steps(b, _steps("b", 2, done))
    assert done == [("a", 0)]  # a's first step at once; b waits
    while later:
        doc, callback, ms = later.pop(0)
        assert ms >= steps.PAUSE_MS
        assert not later  # one step scheduled at a time in the process
        callback()
    assert done == [("a", 0), ("a", 1), ("a", 2), ("b", 0), ("b", 1)]


def test_the_page_holding_the_turn_closes_and_the_next_one_builds(session_docs, monkeypatch):
    steps, session, later = session_docs
    (a, context_a), (b, _), (c, context_c) = session(), session(), session()
    done = []
    for name, doc in (("a", a), ("b", b), ("c", c)):
        steps.run_in_steps(doc, _steps(name, 2, done))
    _close(c, context_c, monkeypatch)  # a waiting page leaves: its place goes
    later.clear()  # a's next step, dropped with its session
    _close(a, context_a, monkeypatch)
    assert [doc for doc, _, _ in later] == [b]
    while later:
        later.pop(0)[1]()
    assert done == [("a", 0), ("b", 0), ("b", 1)]


def test_a_step_that_fails_hands_the_turn_on(session_docs):
    steps, session, later = session_docs
    (a, _), (b, _) = session(), session()
    done = []
    steps.run_in_steps(a, _steps("a", 3, done, fail_at=1))
    steps.run_in_steps(b, _steps("b", 1, done))
    with pytest.raises(RuntimeError, match="a step 1 failed"):
        later.pop(0)[1]()
    assert [doc for doc, _, _ in later] == [b]
    later.pop(0)[1]()
    assert done == [("a", 0), ("b", 0)]


def test_a_page_arriving_after_the_holder_has_gone_unnoticed_builds_at_once(session_docs, monkeypatch):
    """The holder's session destroyed before its close was told (the callbacks run after):
    a page arriving then does not wait behind it."""
    steps, session, later = session_docs
    (a, context_a), (b, _) = session(), session()
    done = []
    steps.run_in_steps(a, _steps("a", 3, done))
    monkeypatch.setattr(context_a, "_session", type("S", (), {"destroyed": True})())
    steps.run_in_steps(b, _steps("b", 1, done))
    assert done == [("a", 0), ("b", 0)]


def test_each_server_loop_thread_has_turns_of_its_own(session_docs):
    steps, session, later = session_docs
    (a, _), (b, _) = session(), session()
    done = []
    steps.run_in_steps(a, _steps("a", 2, done))
    thread = threading.Thread(target=steps.run_in_steps, args=(b, _steps("b", 2, done)))
    thread.start()
    thread.join()
    assert done == [("a", 0), ("b", 0)]  # b's loop (thread) had no steps running
