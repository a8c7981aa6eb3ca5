"""Helpers for the real-browser tests: skip without Chromium, unless CI requires it."""

import os

import pytest

from app.headless import chromium_path

REQUIRE = os.environ.get("VIBRING_REQUIRE_BROWSER", "") not in ("", "0")


def require_chromium():
    path = chromium_path()
    if os.path.exists(path):
        return
    if REQUIRE:
        pytest.fail(f"VIBRING_REQUIRE_BROWSER is set but Chromium is missing at {path}")
    pytest.skip(f"Chromium not found at {path} (set VIBRING_CHROMIUM)")
