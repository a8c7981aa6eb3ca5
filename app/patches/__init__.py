"""Every use of a private Panel or BokehJS internal, quarantined here (nowhere else).

Each workaround buys measured time on the slider's update path (docs/performance.md) and
relies on something the libraries do not promise. Each has:

* a **version guard**: it is applied only on the versions it was tested on
  (:data:`TESTED`, the same ranges as ``pyproject.toml``'s upper bounds and the lock file);
  elsewhere it is skipped with one logged warning, and the explorer still works, only slower;
* a **check** (:func:`check_all`) that inspects the internal it relies on and raises
  :class:`InternalChanged` if it is not as expected; ``tests/test_patches.py`` runs it, so
  a library upgrade that changes the internal fails the suite loudly instead of silently
  dropping the speed-up.
"""

from __future__ import annotations

from .bokeh import check_class_defaults, check_patch_serializer
from .guard import TESTED, InternalChanged, tested
from .guard import check_at_start as _check_at_start
from .panel import (check_busy_count, check_debounce, check_doc_route, check_html_update,
                    check_mathjax_choice, check_property_updates, check_text_descriptions)


def workaround_checks() -> dict:
    """Each workaround's name (as it asks :func:`.guard.enabled`) → its library and the check of
    the internal it relies on. The BokehJS ones (3, 6) are checked in the browser by the
    tests."""
    return {"respond_immediately": ("panel", check_debounce),
            "LiveHTML": ("panel", check_html_update),
            "request limits": ("panel", check_doc_route),
            "lean property updates": ("panel", check_property_updates),
            "class defaults cache": ("bokeh", check_class_defaults),
            "plain-text descriptions": ("panel", check_text_descriptions),
            "lean patch serializer": ("bokeh", check_patch_serializer),
            "no busy count": ("panel", check_busy_count),
            "MathJax if used": ("panel", check_mathjax_choice)}


def check_at_start() -> dict[str, str]:
    """:func:`.guard.check_at_start` of every workaround (:func:`workaround_checks`)."""
    return _check_at_start(workaround_checks())


def check_all() -> None:
    """Raise :class:`InternalChanged` unless every internal used here is as tested (the
    BokehJS one is checked in the browser by the tests)."""
    for package in TESTED:
        if not tested(package):
            raise InternalChanged(f"{package} is outside the tested range {TESTED[package]}")
    check_debounce()
    check_html_update()
    check_doc_route()
    check_property_updates()
    check_class_defaults()
    check_text_descriptions()
    check_patch_serializer()
    check_busy_count()
    check_mathjax_choice()
