"""`vibring serve`: the explorer on a Bokeh/Tornado server, with /liveness and clean shutdown."""

from __future__ import annotations

import os
import signal

DEFAULT_PORT = 5006


def serve(port: int | None = None, address: str = "127.0.0.1",
          allow_websocket_origin: list[str] | None = None, num_procs: int = 1,
          show: bool = False) -> None:
    """Serve the explorer at ``/`` until Ctrl-C or SIGTERM.

    Parameters
    ----------
    port : int, optional
        Default ``$VIBRING_PORT`` or 5006.
    address : str
        Interface to bind, default loopback.
    allow_websocket_origin : list of str, optional
        ``HOST[:PORT]`` origins allowed to open the websocket; default ``localhost:PORT`` and
        ``127.0.0.1:PORT``.
    num_procs : int
        Worker processes (Tornado fork), default 1.
    """
    import panel as pn

    from .explorer import TITLE, create_app

    if port is None:
        text = os.environ.get("VIBRING_PORT", str(DEFAULT_PORT))
        try:
            port = int(text)
        except ValueError:
            raise ValueError(f"VIBRING_PORT must be an integer in [1, 65535]; got {text!r}"
                             ) from None
    if not 0 < port < 65536:
        raise ValueError(f"port must be in [1, 65535]; got {port}")
    if num_procs < 1:
        raise ValueError(f"num_procs must be in [1, inf); got {num_procs}")
    origins = list(allow_websocket_origin or [])
    if not origins:
        origins = [f"localhost:{port}", f"127.0.0.1:{port}"]
        if address not in ("127.0.0.1", "localhost", "0.0.0.0", ""):
            origins.append(f"{address}:{port}")
    server = pn.serve({"/": create_app}, port=port, address=address, websocket_origin=origins,
                      num_procs=num_procs, show=show, start=False, title=TITLE,
                      liveness=True, verbose=False)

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


def main(argv: list[str] | None = None) -> int:
    from vibring_core.cli import main as cli_main

    return cli_main(["serve", *(argv or [])])


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(__import__("sys").argv[1:]))
