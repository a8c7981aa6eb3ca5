"""The ``/components`` route, bounded: a URL never imports a module, and behind a login.

Panel serves a component's own files at ``/components/<module>/<class>/<attribute>/<path>``
(:class:`panel.io.server.ComponentResourceHandler`) and imports ``<module>`` to find them.
Any installed module can be named that way, so a GET ran module top levels on the server:
``/components/app.__main__/x/y/z`` started a second ``vibring serve`` that took the process
down, ``/components/this/x/y/z`` printed the Zen of Python into the log. The explorer's
page loads only its own components' scripts that way (``app/ui/slider.js`` and the like), so
this route serves only modules of the packages in :data:`COMPONENT_PACKAGES` and the modules
in :data:`COMPONENT_MODULES` that are *already imported*, never importing one, and, when the
server has a login, only to a visitor who is logged in.

The route is one of :func:`panel.serve`'s public ``extra_patterns``: it is tried before
Panel's own ``/components`` route, which then never sees a request.
"""

from __future__ import annotations

import sys

from panel.io.resources import COMPONENT_PATH
from panel.io.server import AuthenticatedStaticFileHandler, ComponentResourceHandler
from tornado.web import HTTPError

#: Top-level packages whose components' files a page may load through ``/components``.
COMPONENT_PACKAGES = ("panel",)
#: The explorer's own modules whose components' scripts a page loads (each its ``_bundle``).
COMPONENT_MODULES = ("app.ui.slider", "app.ui.viewport", "app.ui.dropper")


def allowed_module(name: str) -> bool:
    """Whether ``/components`` may serve a file of module ``name``: one of
    :data:`COMPONENT_PACKAGES` (or a submodule) or of :data:`COMPONENT_MODULES`, already
    imported. (Panel's handler then serves only the files the named component lists.)"""
    return ((name.split(".", 1)[0] in COMPONENT_PACKAGES or name in COMPONENT_MODULES)
            and name in sys.modules)


class BoundedComponentHandler(ComponentResourceHandler, AuthenticatedStaticFileHandler):
    """Panel's component-file handler that refuses (404) any module :func:`allowed_module`
    does not allow, before Panel would import it; the login is asked for as Panel asks it for
    its static directories (:class:`panel.io.server.AuthenticatedStaticFileHandler`)."""

    def parse_url_path(self, path: str) -> str:
        module = path.split("/", 1)[0]
        if not allowed_module(module):
            raise HTTPError(404)
        return super().parse_url_path(path)

    def log_exception(self, typ, value, tb):  # a refused URL is one access-log line, no trace
        if not isinstance(value, HTTPError):
            super().log_exception(typ, value, tb)


def component_routes() -> list[tuple]:
    """The ``extra_patterns`` for :func:`panel.serve`: the bounded ``/components`` route."""
    return [(rf"/{COMPONENT_PATH}(.*)", BoundedComponentHandler, {})]
