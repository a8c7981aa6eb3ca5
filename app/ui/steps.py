"""Work a session's page does a step at a time, with the server's loop free between steps.

One process serves many sessions on one event loop: a callback that runs for 0.4 s (a
joining page's second build, ~0.4 s here idle and twice that on a loaded machine) holds
every other session's update that long. Here such work is a generator, one step per
``yield``, each step a callback of the loop followed by a pause as long as it took (at least
:data:`PAUSE_MS`); a step that comes due late, the loop busy with other sessions' work,
waits again, :data:`MAX_WAIT_MS` at most in all. The next step on the loop's next tick is no
pause: an update takes the loop several ticks to read, apply and answer, and it waited for
a step at each (``benchmarks/joins.py``: the open page's updates during joins).
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import panel as pn

#: The least pause of the server's loop after a step [ms].
PAUSE_MS = 20.0
#: A step that comes due this late [ms] finds the loop busy with other sessions' work, and
#: waits for a quieter moment, for at most :data:`MAX_WAIT_MS` in all [ms].
BUSY_MS = 10.0
MAX_WAIT_MS = 3000.0


def run_in_steps(doc, steps: Iterator) -> None:
    """Run ``steps`` (an iterator: each ``next`` is a step) on ``doc``'s session: the first
    now, each under one held update of the page (``pn.io.hold``), the others after their
    pauses; they stop when the session has gone. Outside a session (a script, a test): all
    at once."""
    if doc is None or doc.session_context is None:
        for _ in steps:
            pass
        return

    def step(due: float | None = None, waited_ms: float = 0.0) -> None:
        context = doc.session_context
        if context is None or context.destroyed:  # the page has gone
            return
        now = time.perf_counter()
        if due is not None:
            late_ms = 1e3 * (now - due)
            if late_ms > BUSY_MS and waited_ms < MAX_WAIT_MS:  # busy: a quieter moment
                later(PAUSE_MS, waited_ms + late_ms + PAUSE_MS)
                return
        with pn.io.hold(doc):
            more = next(steps, StopIteration) is not StopIteration
        if more:  # the loop is the other sessions' for as long again
            later(max(PAUSE_MS, 1e3 * (time.perf_counter() - now)), 0.0)

    def later(ms: float, waited_ms: float) -> None:
        due = time.perf_counter() + ms / 1e3

        def next_step() -> None:
            step(due, waited_ms)

        doc.add_timeout_callback(next_step, ms)

    step()
