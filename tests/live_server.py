"""A real ``hexapod-cpg serve`` in a subprocess on a free loopback port (server tests)."""

from __future__ import annotations

import base64
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parent.parent


def wait_for(fetch, predicate, timeout_s: float = 5.0, every_s: float = 0.05):
    """Poll ``fetch()`` until ``predicate(value)`` or the timeout; returns the last value."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = fetch()
        if predicate(value) or time.monotonic() > deadline:
            return value
        time.sleep(every_s)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stalled_client(port: int) -> socket.socket:
    """A WebSocket client that shakes hands and then never reads a byte."""
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    return sock


class LiveServer:
    """``with LiveServer(data_dir, "--speed", "max") as server: server.url ...``"""

    def __init__(self, data_dir: Path, *flags: str, host: str = "127.0.0.1", token: str | None = None,
                 viser: bool = False):
        self.port = free_port()
        self.host = host
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}/ws"
        self.token = token
        self.viser_port = free_port() if viser else None
        self.args = [sys.executable, "-m", "server.cli", "serve", "--host", host, "--port", str(self.port),
                     "--data-dir", str(data_dir), "--log-level", "warning", *flags]
        self.args += ["--viser-port", str(self.viser_port)] if viser else ["--no-viser"]
        if token:
            self.args += ["--token", token]
        self.log_path = Path(data_dir) / f"server-{self.port}.log"
        self.process: subprocess.Popen | None = None

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"} if self.token else {}

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, headers=self.headers, timeout=10.0)

    def start(self, timeout_s: float = 30.0) -> LiveServer:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        # A file, not a pipe: nobody reading must never block the server.
        with open(self.log_path, "w") as log:
            self.process = subprocess.Popen(self.args, cwd=REPO, env={**os.environ, "PYTHONUNBUFFERED": "1"},
                                            stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited with {self.process.returncode}:\n{self.output()}")
            try:
                if httpx.get(f"{self.url}/api/health", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                time.sleep(0.1)
        self.kill()
        raise RuntimeError("server did not come up")

    def stop(self, timeout_s: float = 20.0) -> int:
        """Ctrl-C, as a user would; returns the exit code."""
        self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout_s)
        finally:
            self.kill()

    def kill(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def output(self) -> str:
        return self.log_path.read_text() if self.log_path.exists() else ""

    def __enter__(self) -> LiveServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        if self.process.poll() is None:
            self.stop()
