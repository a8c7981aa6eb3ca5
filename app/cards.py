"""A sidebar card whose contents are sent to the browser only once it is opened.

A page's cost (the models Bokeh builds, serialises and the browser lays out, on every join)
grows with every control; the design-space cards hold ~40 of them that most visits never
open. Their widgets exist in Python from the start (the explorer reads and sets them), and
become part of the page when the card is first expanded.

Building a card's contents builds Panel models on the server's thread while the next page
may be built on another (:mod:`app.spare`, the session build thread); Panel's shared state
is not safe for both at once ("dictionary changed size during iteration" here, and the
card's controls never arrived). :data:`BUILD_LOCK` is held by every build off the server's
thread; a card takes it without waiting (the server's thread never blocks on a build) and
tries again :data:`RETRY_MS` later when a build holds it.
"""

from __future__ import annotations

import threading

import panel as pn

#: Held while Panel models are built: a whole page off the server's thread, or a card's
#: contents on it.
BUILD_LOCK = threading.RLock()
#: A card whose contents wait for a build tries again after this [ms].
RETRY_MS = 50


def lazy_card(title: str, contents: list, **params) -> pn.Card:
    """A collapsed card that gets ``contents`` when first expanded."""
    card = pn.Card(title=title, collapsible=True, collapsed=True,
                   sizing_mode="stretch_width", margin=(4, 2), **params)

    def fill() -> None:
        if card.objects:
            return
        doc = pn.state.curdoc
        if not BUILD_LOCK.acquire(blocking=False):
            if doc is not None and doc.session_context is not None:
                doc.add_timeout_callback(fill, RETRY_MS)
                return
            BUILD_LOCK.acquire()  # no server loop to return to: wait for the build
        try:
            card.objects = list(contents)
        finally:
            BUILD_LOCK.release()

    def opened(event) -> None:
        if not event.new:
            fill()

    card.param.watch(opened, "collapsed")
    return card


def built_under_lock(build, *args):
    """``build(*args)`` holding :data:`BUILD_LOCK` (for builds off the server's thread)."""
    with BUILD_LOCK:
        return build(*args)
