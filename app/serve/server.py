"""`vibring serve`: the explorer on a Bokeh/Tornado server, with /liveness and clean shutdown.

:func:`make_server` is the one server factory: ``vibring serve``, ``vibring snapshot``, the
benchmarks and the tests all start the explorer through it.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import signal

from app.serve.config import ServerConfig

DEFAULT_PORT = 5006
#: Largest websocket message a browser may send [bytes] (Bokeh's default: 20 MB). A page's own
#: messages (a slider value, a range change) are well under 10 kB.
WEBSOCKET_MAX_MESSAGE_BYTES = 1_000_000
#: The server pings every open websocket this often [s] and closes one that has not answered
#: within the timeout [s] (Tornado: at most the interval): a frozen tab (socket open, not
#: reading) loses its session instead of keeping it forever.
PING_INTERVAL_S = 20
PING_TIMEOUT_S = 20
#: The socket's messages are compressed (permessage-deflate, zlib level 1: the page's
#: 348 kB document goes as ~125 kB, in ~10 ms). On a 10 kB/s link the ping queued behind the
#: uncompressed document (35 s) timed the connection out; now it waits ~12 s at most.
#: Memory level 5, not zlib's own 8: at 8 a step's seven float32 columns compress in 1.7 ms
#: instead of 3.2 ms here, yet the κ key → painted p50 was 115 ms against 95 ms at 5 (4 × 15
#: presses, pages alternating, the same run; benchmarks/paint.py).
WEBSOCKET_COMPRESSION_LEVEL = 1
WEBSOCKET_COMPRESSION_MEM_LEVEL = 5
#: A session no browser has connected to (a plain ``GET /``) is dropped after this [ms], and
#: sessions are checked this often [ms]: one whose page has gone (its websocket closed) is
#: dropped at the next check (:func:`app.serve.sessions.expire_when_left`).
UNUSED_SESSION_LIFETIME_MS = 15_000
#: A request's head must have arrived this long after its connection opened (or after the
#: previous request on it) [s], and its body this long after the head [s].
HEADER_TIMEOUT_S = 10
BODY_TIMEOUT_S = 30
CHECK_UNUSED_SESSIONS_MS = 1_000


def skip_document_validation(environ=os.environ) -> bool:
    """Stop Bokeh validating each new session's document (``BOKEH_VALIDATE_DOC``), unless the
    operator set that variable. Bokeh walks all ~600 models of every page it builds to check
    their integrity (~0.1 s of a join here, more under load); the explorer's page is the same
    build each time, so ``tests/test_server.py`` validates it once instead
    (``test_the_served_page_passes_bokehs_validation``). Returns whether it was switched off."""
    if "BOKEH_VALIDATE_DOC" in environ:
        return False
    from bokeh.settings import settings

    settings.perform_document_validation.set_value(False)
    return True


def resolve_port(port: int | None) -> int:
    """``port``, else ``$VIBRING_PORT``, else 5006; checked to be in [1, 65535]."""
    if port is None:
        text = os.environ.get("VIBRING_PORT", str(DEFAULT_PORT))
        try:
            port = int(text)
        except ValueError:
            raise ValueError(f"VIBRING_PORT must be an integer in [1, 65535]; got {text!r}"
                             ) from None
    if not 0 < port < 65536:
        raise ValueError(f"port must be in [1, 65535]; got {port}")
    return port


def default_origins(port: int, address: str) -> list[str]:
    """Websocket origins allowed when none are given: this machine on ``port``."""
    origins = [f"localhost:{port}", f"127.0.0.1:{port}"]
    if address not in ("127.0.0.1", "localhost", "0.0.0.0", ""):
        origins.append(f"{address}:{port}")
    return origins


def make_server(port: int, address: str = "127.0.0.1",
                allow_websocket_origin: list[str] | None = None, num_procs: int = 1,
                threaded: bool = False, max_sessions: int | None = None,
                max_builds_per_client: int | None = None, config: ServerConfig | None = None,
                **options):
    """The explorer's server at ``/`` (with ``/liveness``), not yet started.

    Parameters
    ----------
    port : int
        TCP port.
    address : str
        Interface to bind.
    allow_websocket_origin : list of str, optional
        ``HOST[:PORT]`` origins allowed to open the websocket; default
        :func:`default_origins`.
    num_procs : int
        Worker processes (Tornado fork); must be 1 when ``threaded``.
    threaded : bool
        Run in a background thread, already started (tests, snapshots); stop it with
        ``server.stop()``.
    max_sessions, max_builds_per_client : int, optional
        Admission limits (``config``'s fields, given alone): beyond them a page view gets a
        503 "server busy" page that retries by itself.
    config : ServerConfig, optional
        The server's settings (:class:`app.serve.config.ServerConfig`; default its defaults),
        passed down to the page route's and the websocket's admission.
    options
        Passed to :func:`panel.serve`.
    """
    import panel as pn

    from app.ui.page import TITLE
    from app.patches.panel import MAX_URI_CHARS, install_request_limits
    from app.patches import check_at_start

    check_at_start()  # a workaround whose internal changed is turned off, with one log line

    if num_procs < 1:
        raise ValueError(f"num_procs must be in [1, inf); got {num_procs}")
    origins = list(allow_websocket_origin or default_origins(port, address))
    from app.serve import sessions

    limits = {name: value for name, value in (("max_sessions", max_sessions),
                                              ("max_builds_per_client", max_builds_per_client))
              if value is not None}
    config = config or ServerConfig()
    if limits:
        config = dataclasses.replace(config, **limits)  # (checked there)

    def admit(request):
        return sessions.admit(request, config)

    install_request_limits(admit=admit)
    from app.serve import websocket

    websocket.install(admit)  # the same admission for a session a socket would create
    options.setdefault("websocket_max_message_size", WEBSOCKET_MAX_MESSAGE_BYTES)
    options.setdefault("websocket_ping_interval", PING_INTERVAL_S)
    options.setdefault("websocket_ping_timeout", PING_TIMEOUT_S)
    options.setdefault("websocket_compression_level", WEBSOCKET_COMPRESSION_LEVEL)
    options.setdefault("websocket_compression_mem_level", WEBSOCKET_COMPRESSION_MEM_LEVEL)
    options.setdefault("unused_session_lifetime_milliseconds", UNUSED_SESSION_LIFETIME_MS)
    options.setdefault("check_unused_sessions_milliseconds", CHECK_UNUSED_SESSIONS_MS)
    # Tornado closes the connection without an answer when the request head exceeds this;
    # up to it, an over-long link gets the explorer's clean 414 page.
    # A directly exposed server (the Docker image) held 3 000 half-sent requests for 60 s:
    # a request's head must arrive within HEADER_TIMEOUT_S, its body within BODY_TIMEOUT_S
    # (Tornado's defaults: an hour and none). A websocket, once open, is not affected.
    options.setdefault("http_server_kwargs", {"max_header_size": 16 * MAX_URI_CHARS,
                                              "idle_connection_timeout": HEADER_TIMEOUT_S,
                                              "body_timeout": BODY_TIMEOUT_S})
    from app.patches.bokeh import install_class_defaults_cache, install_lean_patch_serializer
    from app.patches.panel import (install_lean_property_updates, install_mathjax_if_used,
                                   install_no_busy_count)

    skip_document_validation()  # validated once by the tests, not on every join
    install_lean_property_updates()  # an update does not look up the page's stylesheets
    install_class_defaults_cache()  # nor Bokeh each class's overridden defaults, each time
    install_lean_patch_serializer()  # nor a ref of every model of the page, each update
    install_no_busy_count()  # nor Panel a process-wide "busy" count of every browser change
    install_mathjax_if_used()  # nor the page MathJax, which no pane of it typesets
    from app.serve.resource_routes import component_routes

    # Before Panel's own routes: a URL may not import a module (app.serve.resource_routes), and a
    # login is rate-limited with safer cookies (app.serve.login).
    routes = component_routes()
    if options.get("basic_auth"):
        from app.serve.login import login_routes

        routes += login_routes()
    options["extra_patterns"] = [*routes, *options.get("extra_patterns", [])]
    if not threaded:  # a server process of its own: its objects frozen, its collections ours
        from app.serve import memory

        memory.own_full_collections()
    return pn.serve({"/": serve_page}, port=port, address=address, websocket_origin=origins,
                    num_procs=num_procs, show=False, start=threaded, threaded=threaded,
                    title=TITLE, liveness=True, verbose=False, **options)


def serve_page() -> None:
    """The page :func:`panel.serve` makes for each session: the explorer's template
    (:func:`app.ui.page.create_app`) with the session's lifecycle wired by the runtime
    (:func:`app.serve.memory.install`: counted, its objects frozen once built, released and
    collected when it closes), attached to the session's document
    (:func:`app.ui.page.attach`; ``None`` returned: Panel keeps that document)."""
    import panel as pn

    from app.serve import memory
    from app.ui.page import attach, create_app

    template = create_app()
    memory.install(pn.state)
    attach(template, pn.state.curdoc)


def end_with_parent(parent: int) -> None:
    """Have the kernel send this process SIGTERM when ``parent`` ends (Linux's
    ``PR_SET_PDEATHSIG``), and end now if it already has. ``--num-procs`` children
    (Tornado's ``fork_processes``) otherwise outlived a stopped parent, still serving."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: children end with the parent's group
        return
    if os.getppid() != parent:  # the parent ended before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def serve(port: int | None = None, address: str = "127.0.0.1",
          allow_websocket_origin: list[str] | None = None, num_procs: int = 1,
          **options) -> None:
    """Serve the explorer at ``/`` until Ctrl-C or SIGTERM (see :func:`make_server`;
    ``options`` go to it, e.g. session signing and authentication)."""
    port = resolve_port(port)
    # Sessions opened and closed, with their count, and refused pages: an operator sees a
    # room; and, as it starts, any workaround a changed library turned off.
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    for name in ("vibring.sessions", "vibring.explorer", "vibring.internals"):
        logging.getLogger(name).addHandler(handler)
        logging.getLogger(name).setLevel(logging.INFO)
    if os.environ.get("VIBRING_JOB_TIMES"):  # each slow job's timing line (docs/performance.md)
        logging.getLogger("vibring.jobs").addHandler(handler)
        logging.getLogger("vibring.jobs").setLevel(logging.DEBUG)
    parent = os.getpid()
    server = make_server(port, address, allow_websocket_origin, num_procs, **options)
    if num_procs > 1:  # here in a forked child: it ends with the process that forked it
        end_with_parent(parent)

    def stop(signum, frame):  # SIGTERM like Ctrl-C: stop the loop, exit 0
        server.io_loop.add_callback_from_signal(server.io_loop.stop)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"vibring explorer on http://{address}:{port}/  (liveness: /liveness)", flush=True)
    server.start()
    try:
        server.io_loop.start()
    finally:
        server.stop()
