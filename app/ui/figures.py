"""What the page's Bokeh figures share."""

from __future__ import annotations

import contextlib


def lean(renderer):
    """``renderer`` without its own nonselection and muted glyphs.

    Bokeh's glyph methods (``figure.line`` and the like) give every renderer two more glyph
    models, drawn only for a selection or a muted legend entry; the page has neither (no
    selection tool, HTML legends). With ``"auto"`` (Bokeh's default) BokehJS derives them in
    the browser when needed, so a page has two models fewer per renderer to build, send and
    receive on every join (~35 of its ~560). Returns ``renderer``.
    """
    renderer.nonselection_glyph = "auto"
    renderer.muted_glyph = "auto"
    return renderer


def lean_all(fig):
    """:func:`lean` for every renderer of ``fig``; returns ``fig``."""
    for renderer in fig.renderers:
        lean(renderer)
    return fig


@contextlib.contextmanager
def frozen(model):
    """Bokeh's model graph held (``Document.models.freeze``) while ``model``'s figure gains
    renderers in a live page: each new renderer, and each property set on it, otherwise makes
    Bokeh walk all ~500 of the page's models again (8 walks, 0.63 s of the tolerance band's
    first draw on the session's thread here); one walk at the end. Without a document: as is."""
    doc = getattr(model, "document", None)
    if doc is None:
        yield
        return
    with doc.models.freeze():
        yield
