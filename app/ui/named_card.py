"""The sidebar's named designs: name and keep the design on screen (asking before one is
replaced), load or remove one, read and write a named-designs file, and the table of them
under the plots. What is kept lives in the state (:class:`~app.ui.state.ExplorerState`);
reading a file is untrusted input (:mod:`app.ui.named`)."""

from __future__ import annotations

import io
import logging

import panel as pn

from app.ui import theme
from app.ui.named import clean_name
from app.ui.named import from_json as named_from_json
from app.ui.named import to_json as named_to_json
from app.ui.summary import named_tables_html
from app.ui.widgets import HTML, LiveHTML, message_line, say

log = logging.getLogger("vibring.explorer")

#: The file box's label (the page script gives the box this accessible name).
NAMED_FILE_LABEL = "Read named designs (.json)"


class NamedDesigns(pn.viewable.Viewer):
    """The named designs' controls and table. ``on_change()`` after the kept set changed
    (the page redraws: traces, table, map markers); ``on_load(name)`` loads one (a design,
    or a ring as built)."""

    def __init__(self, state, on_change, on_load, **params):
        super().__init__(**params)
        self.state, self._on_change, self._on_load = state, on_change, on_load
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        self.name_input = pn.widgets.TextInput(label="Name this design",
                                               placeholder="e.g. ceramic stack", **row)
        self.save_button = pn.widgets.Button(label="Save as named design", color="primary",
                                             **row)
        self.select = pn.widgets.Select(label="Named designs", options=[], **row)
        self.load_button = pn.widgets.Button(label="Load", color="light", disabled=True,
                                             sizing_mode="stretch_width", margin=(2, 4))
        self.remove_button = pn.widgets.Button(label="Remove", color="light", disabled=True,
                                               sizing_mode="stretch_width", margin=(2, 4))
        self.file = pn.widgets.FileInput(accept=".json", multiple=False, **row)
        self.download = pn.widgets.FileDownload(
            callback=lambda: io.StringIO(named_to_json(self.state.named)),
            filename="vibring-named-designs.json", label="Named designs JSON", color="light",
            embed=False, **row)
        self.message = message_line()
        self.table = LiveHTML("", name="named_table", margin=(4, 10),
                              sizing_mode="stretch_width", stylesheets=[theme.CSS],
                              visible=False)
        # The name as typed (value_input follows each key): a name typed and saved at once,
        # before the box's change has come in, is not lost.
        self.save_button.on_click(lambda event: self.save(
            self.name_input.value_input or self.name_input.value, replace=False))
        self._replace_asked: str | None = None
        self.load_button.on_click(lambda event: self._on_load(self.select.value))
        self.remove_button.on_click(lambda event: self.remove(self.select.value))
        self.file.param.watch(lambda event: self.read(event.new), "value")

    def said(self, message: str | None) -> None:
        """Show ``message`` under the controls (escaped), or take it away (``None``)."""
        say(self.message, message)

    def changed(self) -> None:
        """The kept set changed: the menu and buttons follow, then the page."""
        names = list(self.state.named)
        with pn.io.hold():
            self.select.options = names
            if names and self.select.value not in names:
                self.select.value = names[-1]
            for button in (self.load_button, self.remove_button):
                button.disabled = not names
            self._on_change()

    def save(self, name: str, replace: bool = True) -> None:
        """Keep the current design under ``name`` (a trace on every plot, a table row).
        With ``replace=False`` (the Save button) a name already kept is not overwritten at
        once: the first click says so, a second click with the same name replaces it."""
        name = name or f"Design {len(self.state.named) + 1}"
        try:
            cleaned = clean_name(name)
        except ValueError as exc:
            self.said(str(exc))
            return
        if not replace and cleaned in self.state.named and self._replace_asked != cleaned:
            self._replace_asked = cleaned
            self.said(f"a design named {cleaned!r} is kept already: click Save again to "
                      "replace it, or type another name")
            return
        self._replace_asked = None
        try:
            name = self.state.save_named(cleaned)
        except ValueError as exc:
            self.said(str(exc))
            return
        self.said(None)
        self.select.value = None
        self.changed()
        self.select.value = name

    def remove(self, name: str | None) -> None:
        self.state.remove_named(name)
        self.changed()

    def read(self, data: bytes | None) -> None:
        """Add the designs of an uploaded named-designs file (validated; problems said)."""
        if not data:
            return
        try:
            designs, problems = named_from_json(data, type(self.state.design))
        except ValueError as exc:
            self.said(str(exc))
            return
        except Exception as exc:  # whatever a hostile file does, it is said, never lost
            log.warning("a named-designs file was refused: %s", type(exc).__name__)
            self.said(f"the file could not be read ({type(exc).__name__}); expected a "
                      "vibring named-designs file")
            return
        problems += self.state.add_named(designs)
        self.said("; ".join(problems) if problems else None)
        self.changed()

    def draw(self, current, checks, named: dict) -> None:
        """The table of the kept designs (name → ``(spectra, checks)``) beside the current
        one; hidden while none is kept."""
        if not named and not self.table.visible:
            return
        table = (named_tables_html(current, checks, named, self.state.unit_system) if named
                 else "")
        if self.table.object != table:
            self.table.object = table
        self.table.visible = bool(named)

    def sidebar(self) -> list:
        """The controls, in the sidebar's order."""
        return [self.name_input, self.save_button, self.select,
                pn.Row(self.load_button, self.remove_button, margin=(0, 4),
                       sizing_mode="stretch_width"),
                self.message, HTML(NAMED_FILE_LABEL + ":", margin=(4, 10, 0, 10)),
                self.file, self.download]

    def __panel__(self):
        return pn.Column(*self.sidebar(), sizing_mode="stretch_width", margin=0)
