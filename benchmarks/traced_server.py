"""`vibring serve` with the websocket traffic timed, for the benchmark's live server-side figure.

    python benchmarks/traced_server.py PORT TRACE_FILE

Every frame received and sent is recorded in memory as ``(time_ms, "recv"|"send", bytes)`` and
written to TRACE_FILE as JSON when the server stops (SIGTERM). Nothing else changes.
"""

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main() -> int:
    from bokeh.server.views.ws import WSHandler
    from tornado.websocket import WebSocketHandler

    from app.cli import main as cli_main

    port, out = sys.argv[1], Path(sys.argv[2])
    frames = []
    on_message, write_message = WSHandler.on_message, WebSocketHandler.write_message

    async def traced_on_message(self, fragment):
        frames.append((time.perf_counter() * 1e3, "recv", len(fragment)))
        return await on_message(self, fragment)

    def traced_write_message(self, message, binary=False):
        frames.append((time.perf_counter() * 1e3, "send", len(message)))
        return write_message(self, message, binary)

    WSHandler.on_message = traced_on_message
    WebSocketHandler.write_message = traced_write_message
    try:
        return cli_main(["serve", "--port", port])
    finally:
        out.write_text(json.dumps(frames))


if __name__ == "__main__":
    sys.exit(main())
