"""Work that follows the design without holding up a slider: the map, the sensitivities, the
tolerance bands and the optimiser.

A :class:`Job` computes the newest request only ("latest wins"): requests that arrive while one
runs replace each other, and the one left runs next. Fast work (the batched path, a few tens of
ms) runs on the session's own thread at the next tick, after the plots' update is sent; slow
work (design by design, Monte Carlo, the optimiser) runs on a small shared thread pool and its
result is drawn back on the session's thread. Without a served session (tests, the snapshot)
everything runs at once, in order.
"""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import panel as pn

log = logging.getLogger("vibring.jobs")

#: Threads shared by every session of the process for slow work (2 cores on the reference
#: machine; numpy releases the GIL in the array work).
WORKERS = 2
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def pool() -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(WORKERS, thread_name_prefix="vibring-work")
        return _pool


#: Slow work shows progress once it has run this long [ms].
BUSY_AFTER_MS = 300


class Job:
    """One kind of background work of one session.

    Parameters
    ----------
    apply : callable
        ``apply(key, result)`` on the session's thread (under ``pn.io.hold`` by the caller's
        choice); the result of the newest request.
    fail : callable
        ``fail(key, exc)`` with a ``ValueError`` the work raised (shown beside its control).
    busy : callable, optional
        ``busy(True)`` once slow work has run for :data:`BUSY_AFTER_MS` (a progress bar for
        work a user waits for, no flicker for a 30 ms map), ``busy(False)`` when the last
        request is done.
    name : str
        What the work is, for the timing line logged at DEBUG (``vibring.jobs``) after each
        slow piece: how long it waited for a worker, ran, waited for the session's thread
        and took to draw (issue 28 #15: where a job's time in the page goes).
    """

    def __init__(self, apply, fail, busy=None, name: str = "job"):
        self._apply, self._fail, self._busy = apply, fail, busy
        self.name = name
        #: Wall-clock times [s, ``time.time``] of the last slow piece: ``submitted``,
        #: ``started``, ``ran`` (on the worker), ``picked`` (back on the session's thread),
        #: ``drawn``.
        self.trace: dict[str, float] = {}
        self._pending = None  # (key, fn, slow)
        self._running = False
        self._busy_on = False
        self._busy_token = None
        self.done_key = None
        self.wanted = None  # the newest key asked for: only its result is drawn
        #: Seconds the last piece of work took.
        self.seconds = 0.0

    def request(self, key, fn, slow: bool = False, doc=None, inline: bool = False) -> None:
        """Compute ``fn()`` for ``key`` unless it is the key already shown or being computed:
        ``inline`` at once (its result goes out with the caller's update), ``slow`` on a
        worker thread, else at the session's next tick."""
        self.wanted = key
        if key == self.done_key:  # shown already (a result still running will be dropped)
            self._pending = None
            return
        self._pending = (key, fn, slow)
        if self._running:
            return
        if inline or doc is None or doc.session_context is None:
            self._run_now()
            return
        self._running = True
        if slow:
            self._start_slow(doc)
        else:
            doc.add_next_tick_callback(lambda: self._tick(doc))

    def _run_now(self) -> None:
        while self._pending is not None:
            key, fn, _ = self._pending
            self._pending = None
            self._finish(key, *self._call(fn))

    @staticmethod
    def _call(fn):
        start = time.perf_counter()
        try:
            return fn(), None, time.perf_counter() - start
        except ValueError as exc:
            return None, exc, time.perf_counter() - start

    def _finish(self, key, result, exc, seconds) -> None:
        self.seconds = seconds
        if key != self.wanted:  # asked for something else meanwhile
            return
        with pn.io.hold():  # what it draws goes out as one message
            if exc is not None:
                self.done_key = None
                self._fail(key, exc)
                return
            self.done_key = key
            self._apply(key, result)

    def _tick(self, doc) -> None:
        if self._pending is None:
            self._idle()
            return
        key, fn, slow = self._pending
        if slow:  # a slow request replaced a fast one while it waited
            self._start_slow(doc)
            return
        self._pending = None
        self._finish(key, *self._call(fn))
        self._next(doc)

    def _start_slow(self, doc) -> None:
        key, fn, _ = self._pending
        self._pending = None
        if self._busy is not None and not self._busy_on and self._running:
            self._busy_on = True
            token = self._busy_token = object()

            def show():
                if self._busy_on and self._busy_token is token:
                    self._busy(True)

            try:
                doc.add_timeout_callback(show, BUSY_AFTER_MS)
            except Exception:  # a document without timeouts (a test's stand-in): at once
                show()
        trace = {"submitted": time.time()}

        def timed():
            trace["started"] = time.time()
            try:
                return self._call(fn)
            finally:
                trace["ran"] = time.time()

        future = pool().submit(timed)

        def back(done):
            try:
                doc.add_next_tick_callback(
                    lambda: self._slow_done(doc, key, done.result(), trace))
            except Exception:  # the session has gone meanwhile: nothing to draw
                log.debug("session closed before its work finished", exc_info=True)

        future.add_done_callback(back)

    def _slow_done(self, doc, key, outcome, trace: dict) -> None:
        picked = time.time()
        self._finish(key, *outcome)  # dropped when a newer request came meanwhile
        trace.update(picked=picked, drawn=time.time())
        self.trace = trace
        if log.isEnabledFor(logging.DEBUG):
            log.debug("%s: waited %.0f ms for a worker, ran %.0f ms, waited %.0f ms for the "
                      "session's thread, drew in %.0f ms (submitted at %.3f)",
                      self.name, *(1e3 * (trace[b] - trace[a]) for a, b in (
                          ("submitted", "started"), ("started", "ran"),
                          ("ran", "picked"), ("picked", "drawn"))), trace["submitted"])
        self._next(doc)

    def _next(self, doc) -> None:
        if self._pending is None:
            self._idle()
            return
        _, _, slow = self._pending
        if slow:
            self._start_slow(doc)
        else:
            doc.add_next_tick_callback(lambda: self._tick(doc))

    def _idle(self) -> None:
        self._running = False
        if self._busy_on:
            self._busy_on = False
            self._busy_token = None
            self._busy(False)

    @property
    def running(self) -> bool:
        return self._running


#: How long the design must rest before work that need not follow every step runs [ms].
REST_MS = 250


class AfterRest:
    """Run something once the design has rested :data:`REST_MS` (each new call restarts the
    wait): work a drag need not pay for on every step. Without a session: at once."""

    def __init__(self, ms: int = REST_MS):
        self.ms = ms
        self._handle = None

    def call(self, doc, fn) -> None:
        if doc is None or doc.session_context is None:
            fn()
            return
        self.cancel(doc)

        def run():
            self._handle = None
            fn()

        self._handle = doc.add_timeout_callback(run, self.ms)

    def cancel(self, doc) -> None:
        if self._handle is not None:
            try:
                doc.remove_timeout_callback(self._handle)
            except ValueError:  # it ran already
                pass
            self._handle = None
