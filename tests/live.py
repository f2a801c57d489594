"""A real uvicorn server of the service on a free loopback port, run in a thread of the test process."""

from __future__ import annotations

import socket
import threading
import time

import uvicorn

from service.http.app import create_app
from service.runtime.settings import Settings

# Small searches (a few tenths of a second each) for the tests; a default plan takes about a second.
TINY_PLAN = {
    "object": "mug",
    "region": {"counts": [1, 1, 2], "orientations": 4},
    "human_resolution": {"metres": 0.05, "radians": 1.0},
    "top_k": 1,
}


def loopback_socket() -> socket.socket:
    """A socket bound to a free port of 127.0.0.1, not yet listening (connections to it are refused).

    Its protocol is IPPROTO_TCP, not 0: asyncio sets TCP_NODELAY only on such sockets' connections, and without
    it a kept-alive connection waits 40 ms per answer (Nagle's algorithm against delayed ACKs).
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.bind(("127.0.0.1", 0))
    return sock


class LiveServer:
    """`with LiveServer(settings) as server:` serves on `server.url` until the block ends."""

    def __init__(self, settings: Settings | None = None, sock: socket.socket | None = None):
        self.settings = settings if settings is not None else Settings()
        self.sock = sock if sock is not None else loopback_socket()
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        config = uvicorn.Config(create_app(self.settings), log_level="warning", timeout_graceful_shutdown=5)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the test server did not start")
            time.sleep(0.01)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.sock.close()
