"""`vibring snapshot`: the full dashboard rendered in headless Chromium, plus the spectra JSON."""

from __future__ import annotations

import os

from vibring_core import Design, compute_spectra
from vibring_core.export import spectra_json

from app.headless import launch, served_explorer, wait_for_render
from vibring_core.links import design_url


def snapshot(design: Design, output_dir: str, width: int = 1600, height: int = 1000
             ) -> list[str]:
    """Write ``explorer.png`` (the page at ``width``×``height``) and ``spectra.json``.

    Returns the two paths. Raises ``ValueError`` for an invalid design or size and
    ``FileNotFoundError`` when Chromium is missing.
    """
    from playwright.sync_api import sync_playwright

    for name, value in (("width", width), ("height", height)):
        if not 320 <= value <= 8000:
            raise ValueError(f"{name} must be in [320, 8000] px; got {value}")
    design.validate()
    os.makedirs(output_dir, exist_ok=True)
    json_path = os.path.join(output_dir, "spectra.json")
    png_path = os.path.join(output_dir, "explorer.png")
    with open(json_path, "w", encoding="utf-8") as fh:
        fh.write(spectra_json(compute_spectra(design)) + "\n")
    with served_explorer() as base, sync_playwright() as pw:
        browser = launch(pw)
        try:
            page = browser.new_page(viewport={"width": width, "height": height},
                                    device_scale_factor=1)
            page.goto(design_url(base, design))
            wait_for_render(page)
            page.screenshot(path=png_path)
        finally:
            browser.close()
    return [png_path, json_path]
