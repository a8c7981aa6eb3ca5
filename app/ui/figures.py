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


#: The axis slots :func:`share_stateless` fills with one instance a page.
AXIS_SLOTS = ("ticker", "formatter", "major_label_policy")


def _key(model):
    """What makes two stateless models interchangeable: their type and non-default values."""
    values = model.properties_with_values(include_defaults=False)
    return type(model), tuple(sorted((k, repr(v)) for k, v in values.items()))


def _handles_key(handles):
    """:func:`_key` of a zoom box's ``BoxInteractionHandles``, its visuals compared by value."""
    values = handles.properties_with_values(include_defaults=False)
    return type(handles), tuple(sorted((k, repr(v) if k != "all" or v is None else _key(v))
                                       for k, v in values.items()))


def share_stateless(*figures) -> int:
    """Let ``figures`` share one instance of each stateless default model they hold (axis
    tickers, tick formatters and label policies, each renderer's ``AllIndices`` filter and
    its source's ``UnionRenderers`` selection policy, the zoom boxes' handles, drawn only on
    an editable box) where their settings are equal; returns
    how many models the page no longer holds.

    Bokeh gives every axis, renderer and source its own instances (~65 of the page's ~510
    models); each is one more model to serialise, send and build in the browser on every join
    (issue 26: a lighter page). Call before the figures join a document. A model that app
    code later replaces (the map's colour-bar ticker) is simply replaced; no code here
    mutates a shared one. Not shared: scales, views (``CDSView`` caches its indices per
    source), selections and tools, which keep state in the browser.
    """
    from bokeh.models import Axis, BoxAnnotation, ColumnDataSource, GlyphRenderer

    shared: dict = {}
    before = set()

    def one(model):
        before.add(model.id)
        return shared.setdefault(_key(model), model)

    for fig in figures:
        for model in list(fig.references()):
            if isinstance(model, Axis):
                for slot in AXIS_SLOTS:
                    value = getattr(model, slot)
                    if value is not None and not getattr(value, "ticker", None):
                        setattr(model, slot, one(value))
            elif isinstance(model, GlyphRenderer) and model.view is not None:
                model.view.filter = one(model.view.filter)
            elif isinstance(model, ColumnDataSource):
                model.selection_policy = one(model.selection_policy)
            elif (isinstance(model, BoxAnnotation) and not model.editable
                  and model.handles is not None):
                # The zoom box's handles and their visuals, drawn only on an editable box.
                handles = model.handles
                key = _handles_key(handles)
                first = shared.setdefault(key, handles)
                before.update(m.id for m in (handles, handles.all) if m is not None)
                if first is handles and handles.all is not None:
                    shared[(key, "all")] = handles.all
                model.handles = first
    return len(before) - len({m.id for m in shared.values()})
