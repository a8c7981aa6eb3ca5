"""A file dropper that sends records in pieces and is bounded on the server
(:class:`RecordsDropper`).

Panel's ``FileDropper`` (FilePond) buffers every chunk a client sends: bounding it on the
server took two of its private names (``_process_event``, ``_file_buffer``), and its bundle
came with the page. This one stands on Panel's public ``JSComponent``: the browser's own
``<input type="file">`` and a drop zone; each file is read in :data:`CHUNK_BYTES` pieces and
sent as a message (``send_msg``, base64), one at a time, the next after the server's answer
(the synced ``received`` count), so a record of many MB crosses the websocket under its 1 MB
message limit without filling it. The browser refuses too many or too big files before
anything is sent; the server refuses them again (a client need not run the script), and out
of order or malformed pieces. Names are shown as text (``textContent``): they are untrusted.
"""

from __future__ import annotations

import base64
import binascii

import param
from panel.custom import JSComponent

from app.ui import theme

#: One piece of a file [bytes] (base64 makes it 4/3 larger; under the 1 MB message limit).
CHUNK_BYTES = 512 * 1024
#: Longest file name kept [characters].
MAX_NAME_CHARS = 200

_CSS = f"""
:host {{ font-family: {theme.FONT}; font-size: 12px; }}
.vr-zone {{ border: 1px dashed #999; border-radius: 4px; padding: 8px; background: #fafafa;
  color: #333; }}
.vr-zone.vr-over {{ border-color: {theme.BLUE}; background: #eef4fb; }}
.vr-zone input {{ font: inherit; max-width: 100%; }}
.vr-zone input:focus-visible, .vr-zone button:focus-visible {{
  outline: 2px solid {theme.BLUE}; outline-offset: 2px; }}
.vr-files {{ margin: 4px 0 0 0; padding: 0; list-style: none; color: #555; }}
.vr-files:not(:empty)::before {{ content: "Held: "; }}
.vr-files li {{ display: inline; overflow-wrap: anywhere; }}
.vr-files li + li::before {{ content: " · "; }}
.vr-note {{ color: #b00020; margin-top: 4px; }}
.vr-note:empty {{ display: none; }}
.vr-row {{ display: flex; gap: 6px; align-items: center; flex-wrap: wrap; }}
.vr-row button {{ font: inherit; padding: 1px 6px; }}
"""



def _size(n: int) -> str:
    """``n`` bytes in words: whole MB from 1 MB, else bytes."""
    return f"{n // 2 ** 20} MB" if n >= 2 ** 20 else f"{n} bytes"


class RecordsDropper(JSComponent):
    """Files dropped or chosen, sent in pieces, kept in :attr:`files` (name → bytes).

    ``on_files(callback)`` is called with every file held each time one arrives or the list
    is cleared. At most ``most_files`` files of ``most_file_bytes`` each and ``most_bytes``
    in all: beyond, the browser sends nothing and the server refuses the piece (its buffer
    dropped), with :attr:`refused` saying why (shown in the dropper, and given to the
    callbacks' owner to say beside its card).
    """

    accept = param.String(default="", doc="What the chooser offers (``.csv,.tdms``).")
    label = param.String(default="Files", doc="The chooser's name for screen readers.")
    most_files = param.Integer(default=12, bounds=(1, None))
    most_file_bytes = param.Integer(default=50 * 2 ** 20, bounds=(1, None), doc="[bytes]")
    most_bytes = param.Integer(default=100 * 2 ** 20, bounds=(1, None), doc="[bytes]")
    chunk_bytes = param.Integer(default=CHUNK_BYTES, bounds=(1024, 700 * 1024), doc="[bytes]")
    names = param.List(default=[], item_type=str, doc="The files held, in arrival order.")
    received = param.Integer(default=0, doc="Pieces answered (the browser sends the next).")
    refused = param.String(default="", doc="Why the last piece was refused (empty: it was not).")

    #: Its script, an ES module served as a file (Panel's ``_bundle``: see app/ui/slider.py).
    _esm = _bundle = "dropper.js"
    _stylesheets = [_CSS]

    def __init__(self, **params):
        super().__init__(**params)
        self.files: dict[str, bytes] = {}
        self.pending: dict[str, list[bytes]] = {}
        self._callbacks: list = []
        self.on_msg(self.receive)

    def on_files(self, callback) -> None:
        """Call ``callback(files)`` (name → bytes) whenever the files held change."""
        self._callbacks.append(callback)

    def set_files(self, files: dict) -> None:
        """Hold ``files`` (name → bytes or text) as if dropped, and tell the callbacks."""
        self.pending.clear()
        self.files = {str(k)[:MAX_NAME_CHARS]: v for k, v in dict(files).items()}
        self._changed()

    def receive(self, event) -> None:
        """A message from the browser: a piece ``{name, type, chunk, total, data}`` (chunk
        counted from 1, data base64) or ``{clear: true}``; anything else is refused."""
        data = getattr(event, "data", event)
        if isinstance(data, dict) and data.get("clear") is True:
            self.refused = ""
            self.set_files({})
            return
        try:
            self.take(data)
            self.refused = ""
        except ValueError as err:
            self.refused = str(err)
            self._changed()
        self.received += 1

    def take(self, piece) -> None:
        """Add one piece; raise ``ValueError`` (its buffer dropped) if it is malformed, out of
        order, or would pass the bounds."""
        if not isinstance(piece, dict):
            raise ValueError("a piece of a file was not understood: refused")
        name, chunk, total, text = (piece.get(k) for k in ("name", "chunk", "total", "data"))
        if not isinstance(name, str) or not name:
            raise ValueError("a piece of a file came without its name: refused")
        name = name[:MAX_NAME_CHARS]
        if (not isinstance(chunk, int) or not isinstance(total, int) or isinstance(chunk, bool)
                or not 1 <= chunk <= total or not isinstance(text, str)
                or len(text) > 4 * self.chunk_bytes // 3 + 4):
            self.pending.pop(name, None)
            raise ValueError(f"{name}: a piece of it was not understood: refused")
        if chunk > 1 and len(self.pending.get(name, ())) != chunk - 1:
            self.pending.pop(name, None)
            raise ValueError(f"{name}: its pieces came out of order: refused")
        try:
            raw = base64.b64decode(text, validate=True)
        except (binascii.Error, ValueError):
            self.pending.pop(name, None)
            raise ValueError(f"{name}: a piece of it was not base64: refused") from None
        parts = [] if chunk == 1 else self.pending[name]
        size = sum(map(len, parts)) + len(raw)
        held = size + sum(len(v) for k, v in self.files.items() if k != name) + sum(
            len(p) for k, ps in self.pending.items() if k != name for p in ps)
        count = len(set(self.files) | set(self.pending) | {name})
        if (size > self.most_file_bytes or held > self.most_bytes
                or count > self.most_files):
            self.pending.pop(name, None)
            raise ValueError(f"{name}: refused, the campaign would pass {self.most_files} "
                             f"records, {_size(self.most_file_bytes)} a record or "
                             f"{_size(self.most_bytes)} in all")
        parts.append(raw)
        if chunk < total:
            self.pending[name] = parts
            return
        self.pending.pop(name, None)
        self.files = {**{k: v for k, v in self.files.items() if k != name},
                      name: b"".join(parts)}
        self._changed()

    def _changed(self) -> None:
        self.names = list(self.files)
        for callback in self._callbacks:
            callback(dict(self.files))
