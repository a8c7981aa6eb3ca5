"""Work a session's page does a step at a time, with the server's loop free between steps,
and one session's steps at a time in a process.

One process serves many sessions on one event loop: a callback that runs for 0.4 s (a
joining page's second build, ~0.6 s here idle and twice that on a loaded machine) holds
every other session's update that long. Here such work is a generator, one step per
``yield``, each step a callback of the loop followed by a pause as long as it took (at least
:data:`PAUSE_MS`); a step that comes due late, the loop busy with other sessions' work,
waits again, :data:`MAX_WAIT_MS` at most in all. The next step on the loop's next tick is no
pause: an update takes the loop several ticks to read, apply and answer, and it waited for
a step at each (``benchmarks/joins.py``: the open page's updates during joins).

The sessions of a process take turns, first come first served: one session's steps run
until its work is done, then the next session's start (:class:`_Turns`). Each session
pausing only for its own steps, pages that joined together (a room arriving) filled the loop
with steps back to back, and every update waited for one at each of its ticks (the room
benchmark: updates 0.3-0.9 s for the ~13 s the seven pages' rests took); one at a time, the
steps take at most half of the loop's time however many pages build.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Iterator

import panel as pn

#: The least pause of the server's loop after a step [ms].
PAUSE_MS = 20.0
#: A step that comes due this late [ms] finds the loop busy with other sessions' work, and
#: waits for a quieter moment, for at most :data:`MAX_WAIT_MS` in all [ms].
BUSY_MS = 10.0
MAX_WAIT_MS = 3000.0


class _Work:
    """One session's steps: its document and the iterator (running while it holds its
    :class:`_Turns`' turn)."""

    def __init__(self, doc, steps: Iterator):
        self.doc, self.steps = doc, steps

    @property
    def gone(self) -> bool:
        context = self.doc.session_context
        return context is None or context.destroyed


class _Turns:
    """The sessions' steps of one server loop (one thread), one session's at a time: the
    work holding the turn runs to its end; the others wait in the order they came. A session
    that closes gives up its turn or its place (its document's ``on_session_destroyed``: the
    steps it had scheduled are dropped with it)."""

    def __init__(self):
        self.current: _Work | None = None
        self.waiting: collections.deque[_Work] = collections.deque()

    def add(self, work: _Work) -> None:
        work.doc.on_session_destroyed(lambda context: self.left(work))
        if self.current is not None and self.current.gone:  # (its close not yet told)
            self.current = None
        if self.current is None:
            self.current = work
            _step(self, work)
        else:
            self.waiting.append(work)

    def left(self, work: _Work) -> None:
        if work is self.current:
            self.next()
        else:
            try:
                self.waiting.remove(work)
            except ValueError:
                pass

    def next(self, pause_ms: float = PAUSE_MS) -> None:
        """The turn to the first waiting session still open, its first step after
        ``pause_ms``."""
        self.current = None
        while self.waiting:
            work = self.waiting.popleft()
            if not work.gone:
                self.current = work
                _later(self, work, pause_ms, 0.0)
                return


_local = threading.local()


def _turns() -> _Turns:
    """This thread's (its server loop's) :class:`_Turns`."""
    turns = getattr(_local, "turns", None)
    if turns is None:
        turns = _local.turns = _Turns()
    return turns


def run_in_steps(doc, steps: Iterator) -> None:
    """Run ``steps`` (an iterator: each ``next`` is a step) on ``doc``'s session, in its turn
    among the process's sessions (:class:`_Turns`): the first step now if no other
    session's steps are running, each under one held update of the page (``pn.io.hold``),
    the others after their pauses; they stop when the session has gone. Outside a session
    (a script, a test): all at once."""
    if doc is None or doc.session_context is None:
        for _ in steps:
            pass
        return
    _turns().add(_Work(doc, steps))


def _step(turns: _Turns, work: _Work, due: float | None = None, waited_ms: float = 0.0) -> None:
    """One of ``work``'s steps (or, if it comes due late, a later try); then the next, or
    the turn to the next session."""
    if turns.current is not work:  # its turn has ended (a work never gets it back)
        return
    if work.gone:  # the page has gone
        turns.next()
        return
    now = time.perf_counter()
    if due is not None:
        late_ms = 1e3 * (now - due)
        if late_ms > BUSY_MS and waited_ms < MAX_WAIT_MS:  # busy: a quieter moment
            _later(turns, work, PAUSE_MS, waited_ms + late_ms + PAUSE_MS)
            return
    try:
        with pn.io.hold(work.doc):
            more = next(work.steps, StopIteration) is not StopIteration
    except Exception:
        turns.next()
        raise
    # the loop is the other sessions' for as long again
    pause_ms = max(PAUSE_MS, 1e3 * (time.perf_counter() - now))
    if more:
        _later(turns, work, pause_ms, 0.0)
    else:
        turns.next(pause_ms)


def _later(turns: _Turns, work: _Work, ms: float, waited_ms: float) -> None:
    due = time.perf_counter() + ms / 1e3

    def next_step() -> None:
        _step(turns, work, due, waited_ms)

    work.doc.add_timeout_callback(next_step, ms)
