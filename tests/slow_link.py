"""A slow link for tests: a TCP proxy on loopback that forwards at full speed until the
server switches the connection to a websocket, then at most ``rate`` bytes a second each way
(the page's scripts come fast; the socket, which carries the page's document and every
update, is the slow part a 10 kB/s link makes slow)."""

from __future__ import annotations

import asyncio
import contextlib
import threading


@contextlib.contextmanager
def slow_link(target_port: int, rate: float):
    """A proxy to ``127.0.0.1:target_port``; yields its port. Stops with the block."""
    from app.headless import free_port

    port = free_port()
    loop = asyncio.new_event_loop()
    ready = threading.Event()
    server_box = {}

    async def pipe(reader, writer, limited):
        try:
            while chunk := await reader.read(4096 if limited["on"] else 65536):
                writer.write(chunk)
                await writer.drain()
                if limited["on"]:
                    await asyncio.sleep(len(chunk) / rate)
                elif b" 101 Switching Protocols" in chunk:
                    limited["on"] = True
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            writer.close()

    async def handle(client_reader, client_writer):
        try:
            server_reader, server_writer = await asyncio.open_connection("127.0.0.1",
                                                                         target_port)
        except OSError:
            client_writer.close()
            return
        limited = {"on": False}
        await asyncio.gather(pipe(client_reader, server_writer, limited),
                             pipe(server_reader, client_writer, limited))

    async def start():
        server_box["server"] = await asyncio.start_server(handle, "127.0.0.1", port)
        ready.set()

    thread = threading.Thread(target=lambda: (loop.run_until_complete(start()),
                                              loop.run_forever()), daemon=True)
    thread.start()
    ready.wait(10)
    try:
        yield port
    finally:
        async def stop():
            server_box["server"].close()
            for task in asyncio.all_tasks():
                if task is not asyncio.current_task():
                    task.cancel()
        asyncio.run_coroutine_threadsafe(stop(), loop).result(10)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(10)
        loop.close()
