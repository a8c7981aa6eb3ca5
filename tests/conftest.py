"""Shared fixtures, named after the report table or figure they reproduce."""

from __future__ import annotations

import numpy as np
import pytest

from vibring_core import Design, compute_spectra

#: Fixtures that start a real component, and the markers every test using one gets (the
#: quick loop, ``-m "not slow and not browser and not server"``, leaves them out).
MARKERS_OF_FIXTURE = {
    "chromium": ("browser",),
    "page": ("browser", "server"),
    "explorer_url": ("server",),
    "quick_expiry_server": ("server",),
    "dask_cluster": ("cluster", "slow"),
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        for fixture, markers in MARKERS_OF_FIXTURE.items():
            if fixture in item.fixturenames:
                for marker in markers:
                    item.add_marker(marker)


@pytest.fixture
def session_docs(monkeypatch):
    """Documents as a live session's (a session context, no server) for the page's steps
    (``app.ui.steps``), this test's turns alone: ``(steps, session, later)``. ``session()``
    makes one, ``(doc, context)``; the steps' timeout callbacks of every such document are
    recorded in ``later`` as ``(doc, callback, ms)`` instead of run (others, such as the
    analyses' waits for the design to rest, are dropped)."""
    import threading

    from bokeh.document import Document
    from bokeh.server.contexts import BokehSessionContext

    from app.ui import steps

    monkeypatch.setattr(steps, "_local", threading.local())
    later = []

    class Request:
        arguments: dict = {}

    def record(doc, callback, ms):
        if callback.__name__ == "next_step":
            later.append((doc, callback, ms))

    def session():
        doc = Document()
        context = BokehSessionContext(f"sid{id(doc)}", None, doc)
        context._request = Request()
        doc._session_context = lambda: context
        monkeypatch.setattr(doc, "add_timeout_callback",
                            lambda cb, ms, doc=doc: record(doc, cb, ms))
        return doc, context

    return steps, session, later


CASE1_KAPPAS = (0.5, 0.7, 0.9)  # Sec. 3.4.4, Figs 37-38
CASE2_ALPHAS = (0.3, 0.2, 0.1)  # Sec. 3.4.5, Figs 39-40


@pytest.fixture(scope="session")
def table10_case1():
    """Case 1 of the driveline study: κ ∈ {0.5, 0.7, 0.9}, α = 0.2, β = 0.8, φ = 45°, η_b = 0."""
    return {k: compute_spectra(Design(kappa=k, alpha=0.2, eta_b=0.0)) for k in CASE1_KAPPAS}


@pytest.fixture(scope="session")
def table10_case2():
    """Case 2 of the driveline study: α ∈ {0.3, 0.2, 0.1}, κ = 0.7, η_b = 0."""
    return {a: compute_spectra(Design(kappa=0.7, alpha=a, eta_b=0.0)) for a in CASE2_ALPHAS}


@pytest.fixture(scope="session")
def table10_default():
    """The study with the default design (κ 0.7, α 0.2, β 0.8, 45°, η_b 0.01)."""
    return compute_spectra(Design())


@pytest.fixture
def fig25_link_angles():
    """Link angles of Fig. 25 [deg] and its practical deflection range x/a."""
    return np.array([30.0, 35.0, 40.0, 45.0, 50.0, 60.0, 70.0, 80.0]), np.linspace(1e-5, 2e-3, 50)


@pytest.fixture
def nce51_element():
    """Noliac NCE51 soft PZT element (model-notes): d33, ε33T, s33E, plus a 5×5 mm × 0.1 mm plate
    stacked 158 high, the Table 1 NAC2013-H16 stack (15.8 mm, 5 × 5 mm)."""
    eps0 = 8.8541878128e-12
    return dict(n_elements=158, area=25e-6, thickness=1e-4, compliance=19e-12,
                permittivity=1850 * eps0, piezo_constant=460e-12)


# -- real browser ------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def explorer_url():
    """The explorer served in a background thread for the whole session."""
    from browser_support import require_chromium

    require_chromium()
    from app.headless import served_explorer

    with served_explorer() as url:
        yield url


@pytest.fixture(scope="session")
def chromium():
    from browser_support import require_chromium

    require_chromium()
    from playwright.sync_api import sync_playwright

    from app.headless import launch

    with sync_playwright() as pw:
        browser = launch(pw)
        yield browser
        browser.close()


@pytest.fixture
def laptop_page(chromium, explorer_url):
    """A fresh 1280×800 page: where issue 28's clipping and lingering help were seen."""
    context = chromium.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    yield pg
    context.close()


@pytest.fixture
def page(chromium, explorer_url):
    """A fresh 1600×1000 page that records console errors and failed requests."""
    context = chromium.new_context(viewport={"width": 1600, "height": 1000},
                                   accept_downloads=True)
    pg = context.new_page()
    pg.console_errors = []
    pg.on("console", lambda m: pg.console_errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: pg.console_errors.append(str(e)))
    pg.on("requestfailed", lambda r: pg.console_errors.append(f"request failed: {r.url}"))
    yield pg
    context.close()
