"""A sidebar card whose contents are sent to the browser only once it is opened.

A page's cost (the models Bokeh builds, serialises and the browser lays out, on every join)
grows with every control; the design-space cards hold ~40 of them that most visits never
open. Their widgets exist in Python from the start (the explorer reads and sets them), and
become part of the page when the card is first expanded.
"""

from __future__ import annotations

import panel as pn


def lazy_card(title: str, contents: list, **params) -> pn.Card:
    """A collapsed card that gets ``contents`` when first expanded."""
    card = pn.Card(title=title, collapsible=True, collapsed=True,
                   sizing_mode="stretch_width", margin=(4, 2), **params)

    def fill() -> None:
        if not card.objects:
            card.objects = list(contents)

    def opened(event) -> None:
        if not event.new:
            fill()

    card.param.watch(opened, "collapsed")
    return card

