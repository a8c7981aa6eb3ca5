"""Look of the explorer: a colour-blind-safe palette (Okabe-Ito), fonts and page CSS."""

#: Okabe & Ito (2008) colour-blind-safe palette.
BLUE = "#0072B2"
VERMILLION = "#D55E00"
GREEN = "#009E73"
ORANGE = "#E69F00"
PURPLE = "#CC79A7"
SKY = "#56B4E9"
BLACK = "#000000"
GREY = "#6E6E6E"

#: Colours of the three preset overlay designs (report Figs 37-40 use blue/green/red-ish).
PRESET_COLOURS = (VERMILLION, GREEN, PURPLE)
REFERENCE_COLOUR = ORANGE
#: Colours of the named designs' traces (dash-dotted).
NAMED_COLOURS = (GREEN, PURPLE, VERMILLION, SKY, BLACK)

#: One font family everywhere; fonts-dejavu-core is installed by CI, so pixels are stable.
FONT = "DejaVu Sans, Verdana, sans-serif"

STATUS_COLOURS = {"pass": ("#0B6E4F", "#E3F4EC"), "warn": ("#8A5A00", "#FFF3D6"),
                  "fail": ("#A3190B", "#FDE4E0"), "info": ("#30566F", "#E4EEF5")}

#: Page-wide CSS (document head).
PAGE_CSS = f"""
:root, body {{ font-family: {FONT}; }}
@media (max-width: 759px) {{
  #header .app-header {{ min-width: 0; flex: 1 1 0; }}
  #header .title {{ font-size: 1.05rem !important; white-space: normal; line-height: 1.2; }}
  #main {{ padding: 6px 0 12px 0 !important; }}
}}
"""

#: Text for screen readers only (kept in the page, drawn nowhere).
SCREEN_READER_ONLY_CSS = (":host { position: absolute !important; width: 1px; height: 1px; "
                          "overflow: hidden; clip-path: inset(50%); white-space: nowrap; }")

#: An error line under a control (the class sits on the pane's host element).
ERROR_CSS = ":host(.vr-error) { color: #A3190B; font-size: 12px; margin: -4px 0 4px 2px; }"
#: An input's error line, straight in its card: indented as the control's label and box.
CONTROL_ERROR_CSS = ":host(.vr-error) { margin: -4px 14px 4px 18px; }"

#: The explorer's classes, given as ``stylesheets`` to the panes that use them.
CSS = f"""
.vr-headline {{ display: flex; flex-wrap: wrap; gap: 4px 16px; font-size: 14px; }}
.vr-headline b {{ font-size: 17px; }}
.vr-headline .vr-big {{ font-size: 19px; color: {BLUE}; }}
.vr-badge {{ display: inline-block; min-width: 40px; text-align: center; padding: 1px 6px;
             border-radius: 9px; font-weight: bold; font-size: 11px; text-transform: uppercase; }}
.vr-legend {{ display: flex; flex-wrap: wrap; gap: 2px 16px; font-size: 12px; color: #333; }}
.vr-key {{ white-space: nowrap; }}
.vr-verdict {{ font-weight: bold; font-size: 14px; padding: 3px 8px; border-radius: 4px;
               margin: 0 0 4px 0; }}
table.vr-checks {{ border-collapse: collapse; width: 100%; font-size: 13px; }}
table.vr-checks td {{ padding: 3px 6px; border-bottom: 1px solid #e5e5e5; vertical-align: top; }}
table.vr-checks .vr-desc {{ color: #555; font-size: 12px; }}
table.vr-checks .vr-value {{ text-align: right; white-space: nowrap; }}
/* The checks, one item each; redrawn at every step: an item off screen is laid out only when
   scrolled to (content-visibility), so a step lays out the ones in view, not all 14. */
ul.vr-check-list {{ list-style: none; margin: 0; padding: 0; font-size: 13px; }}
ul.vr-check-list > li {{ padding: 3px 6px; border-bottom: 1px solid #e5e5e5;
                        content-visibility: auto; contain-intrinsic-size: auto 90px; }}
ul.vr-check-list .vr-id {{ font-family: DejaVu Sans Mono, monospace; font-size: 10px;
                          color: #777; }}
ul.vr-check-list .vr-margin {{ font-size: 11px; color: #444; white-space: nowrap;
                              margin-left: 4px; }}
ul.vr-check-list .vr-msg {{ margin: 2px 0 0 2px; color: #333; line-height: 1.3; }}
"""
