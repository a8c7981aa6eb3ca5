"""The "Ring as built" card: a ring given by its parts (typed or pasted as JSON, SI), evaluated
in the design's driveline instead of the ring the design derives.

The design's targets and circuit controls are hidden meanwhile (the ring's parts replace them);
the card lists the design numbers the ring implies, read-only. The driveline, ratings and grid
controls stay live. The link carries the parts (``ring_*`` keys).
"""

from __future__ import annotations

import html
import json

import panel as pn

from vibring_core.ring import PART_RANGES, Ring
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme
from app.ui.widgets import HTML, message_line, say, TextArea

#: The most text the ring box takes (a ring is a dozen numbers; the browser stops more, and the
#: server refuses it unread).
MAX_TEXT = 4000
EXAMPLE = ('{"kappa": 0.72, "k_sc": 68e6, "k_cage": 12e6, "link_angle": 45,\n'
           ' "capacitance": 1.6e-6, "shunt": "resistive", "resistance": 140,\n'
           ' "link_stiffness": 49e6}')


def parse_ring_text(text: str) -> Ring:
    """A ring from the box's JSON: the parts object itself, or a ring file's ``{"ring":
    {...}}`` (a ``vibring spectra`` export included; its other entries are not read).

    Raises
    ------
    ValueError
        Empty, too long, not JSON, or a ring the parts do not make (naming the part).
    """
    text = (text or "").strip()
    if not text:
        raise ValueError("type or paste the ring's parts as JSON (SI units), e.g. "
                         + EXAMPLE.replace("\n", ""))
    if len(text) > MAX_TEXT:
        raise ValueError(f"the ring's parts take at most {MAX_TEXT} characters; got "
                         f"{len(text)}")
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"not JSON ({str(exc)[:80]})") from None
    if isinstance(data, dict) and isinstance(data.get("ring"), dict):
        data = data["ring"]
    return Ring.from_dict(data)


def implied_html(spectra, units: UnitSystem = ENGINEERING) -> str:
    """The design numbers a ring implies (read-only), from its evaluated ``spectra``, in
    ``units``."""
    p, d = spectra.inputs, spectra.derived
    rows = [("κ (stack's own)", f"{p['kappa']:.4g}"),
            ("α = k_cage/Re k̃_vr", f"{p['alpha']:.4g}"),
            ("β = f_n/f_n,b", f"{p['beta']:.4g}"),
            ("f_n (natural frequency)", f"{d.f_n_target_hz:.1f} Hz"),
            ("Re k̃_vr at f_n", units.text(d.k_vr_n_n_per_m, "N/m"))]
    if d.kappa_eff is not None:
        rows.append(("κ_eff through the links", f"{d.kappa_eff:.4g}"))
    body = "".join(f"<tr><td>{html.escape(a)}</td><td>{html.escape(b)}</td></tr>"
                   for a, b in rows)
    return ("<div style='font-size:12px'><b>Evaluating the ring as built.</b> The design's "
            "targets and circuit controls are hidden (the ring's parts replace them), and so "
            "are the map, tolerances, sensitivities and optimiser, which analyse a design. It "
            f"implies:<table class='vr-table'>{body}</table></div>")


class RingEntry(pn.viewable.Viewer):
    """The card: the parts box, Evaluate / Start from this design's ring / Back to the design,
    its message line and the implied numbers."""

    def __init__(self, on_evaluate, on_fill, on_back, **params):
        super().__init__(**params)
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        parts = ", ".join(f"{name} in {unit}" for name, (_, _, _, unit, _)
                          in PART_RANGES.items() if name not in ("k_b", "f_nb", "eta_b", "f_in"))
        self.text = TextArea(
            label="Ring parts (JSON, SI)", placeholder=EXAMPLE, max_length=MAX_TEXT,
            height=130, description=f"The ring's parts as a JSON object: {parts}; shunt one "
                                    "of resistive, resonant, negative_capacitance. A ring "
                                    "file's ring entry is taken too.", **row)
        self.evaluate_button = pn.widgets.Button(label="Evaluate this ring", color="primary",
                                                 **row)
        self.fill_button = pn.widgets.Button(label="Start from this design's ring",
                                             color="light", **row)
        self.back_button = pn.widgets.Button(label="Back to the design", color="light",
                                             disabled=True, **row)
        self.message = message_line(name="ring_message")
        self.implied = HTML("", visible=False, margin=(4, 10),
                                    stylesheets=[theme.CSS], sizing_mode="stretch_width",
                                    name="ring_implied")
        self.evaluate_button.on_click(lambda event: on_evaluate(self.text.value_input
                                                                or self.text.value))
        self.fill_button.on_click(lambda event: on_fill())
        self.back_button.on_click(lambda event: on_back())
        self.card = pn.Card(self.text, self.evaluate_button, self.fill_button,
                            self.back_button, self.message, self.implied,
                            title="Ring as built", collapsed=True, sizing_mode="stretch_width",
                            margin=(4, 2))

    def said(self, message: str | None) -> None:
        say(self.message, message)
        if message and self.card.collapsed:
            self.card.collapsed = False

    def show(self, ring: Ring | None, spectra, units: UnitSystem = ENGINEERING) -> None:
        """The card as the state is: a ring evaluated (its parts in the box, what it implies),
        or the design's own."""
        self.back_button.disabled = ring is None
        if ring is not None:
            text = json.dumps(ring.to_dict(), indent=1)
            if (self.text.value or "").strip() != text:
                self.text.value = text
            self.implied.object = implied_html(spectra, units)
            if self.card.collapsed:
                self.card.collapsed = False
        self.implied.visible = ring is not None

    def __panel__(self):
        return self.card
