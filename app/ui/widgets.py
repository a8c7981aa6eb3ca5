"""The widgets the explorer defines: an HTML pane that sends only its text (:class:`LiveHTML`),
inputs whose help is a plain-text tooltip (:class:`TextBox`, :class:`Choice`,
:class:`TextArea`); the load-frame records' dropper is :mod:`app.ui.dropper`.
Each is Panel's own where its workaround is off (:mod:`app.patches`)."""

from __future__ import annotations

import html

import panel as pn
import param

from app.patches.guard import enabled
from app.ui import theme


class HTML(pn.pane.HTML):
    """Panel's HTML pane that never typesets TeX: ``$$…$$`` or ``\\(…\\)`` in what a user
    typed, linked or uploaded (quoted in a message, a file's name) is shown as written, and
    the page need not load MathJax for it (:func:`app.patches.panel.install_mathjax_if_used`).
    Every HTML pane of the explorer is one."""

    disable_math = param.Boolean(default=True, doc="Never typeset TeX (the explorer's own "
                                                   "text has none; a user's is shown as is).")


def message_line(**params) -> HTML:
    """A card's message line under its controls (a refusal, an error), hidden while it has
    nothing to say; :func:`say` fills it. ``params`` go to the pane (its ``name``)."""
    return HTML("", visible=False, css_classes=["vr-error"],
                        stylesheets=[theme.ERROR_CSS], margin=(0, 10),
                        sizing_mode="stretch_width", **params)


def say(line: HTML, message: str | None) -> None:
    """Show ``message`` on a :func:`message_line` after a ⚠, escaped (it may quote what a
    user typed or uploaded), or hide the line (``None`` or empty)."""
    line.object = "" if not message else "⚠ " + html.escape(message, quote=False)
    line.visible = bool(message)


class LiveHTML(HTML):
    """An HTML pane for text that changes on every slider move.

    A change of ``object`` makes :class:`panel.pane.HTML` recompute every property of its model
    (the design's stylesheets included) before sending the one that changed: ~0.8 ms a pane,
    most of the server-side update. This pane sends only the new text; everything else about
    it is Panel's HTML pane (and on an untested Panel it is exactly Panel's HTML pane).
    """

    def _update(self, ref, model) -> None:
        if not enabled("panel", "LiveHTML"):
            return super()._update(ref, model)
        model.update(**self._process_param_change({"object": self.object}))


# -- 11. Panel: a widget's description sent as a plain-text tooltip (``_process_param_change``) --
#: Panel renders every widget's ``description`` as Markdown into an HTML model under a Bokeh
#: ``Tooltip`` (``Widget._process_param_change``): a Markdown parse and one more model per
#: control on every join (27 of each a page), for help texts that are plain (a test keeps
#: every description so: its Markdown is its own text in a paragraph). The explorer's text
#: boxes and menus send the text itself as the tooltip's content, which BokehJS shows as a
#: text node, with Panel's own tooltip position and style.
TOOLTIP_CSS = ":host { white-space: initial; max-width: 300px; }"


def tooltip(text: str):
    """``text`` as a Bokeh tooltip, shown as plain text, styled as Panel's."""
    from bokeh.models import Tooltip

    return Tooltip(content=text, position="right", stylesheets=[TOOLTIP_CSS])


class _TextDescription:
    """A Panel widget whose ``description`` goes to the browser as a :func:`tooltip`
    (Panel's own Markdown tooltip on an untested version)."""

    def _process_param_change(self, params):
        if "description" not in params or not enabled("panel", "plain-text descriptions"):
            return super()._process_param_change(params)
        text = params.pop("description")
        params = super()._process_param_change(params)
        params["description"] = tooltip(text) if text else None
        return params


class TextBox(_TextDescription, pn.widgets.TextInput):
    """A text input whose help is a plain-text tooltip."""


class Choice(_TextDescription, pn.widgets.Select):
    """A menu whose help is a plain-text tooltip."""


class TextArea(_TextDescription, pn.widgets.TextAreaInput):
    """A text area whose help is a plain-text tooltip."""
