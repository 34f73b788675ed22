"""The MBoard emulator in a subprocess, and a real ``hexapod-cpg serve --backend mboard`` on it
(docs/real-robot.md, "Without hardware: the board emulator"): what the ``server_on_emulator``
fixture (tests/conftest.py) yields, and the emulator for tests that drive it alone."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

from live_server import REPO, LiveServer, wait_for


class EmulatorProcess:
    """``hexapod-cpg mboard-emulator --link PATH`` in a subprocess, driven over its stdin."""

    def __init__(self, *flags: str):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "server.cli", "mboard-emulator", *flags],
            cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        # A reader thread: select() on a buffered text pipe misses lines already buffered.
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [self.lines.put(line) for line in self.process.stdout], daemon=True).start()
        self.device = self._line_starting("device ").split()[1]

    def _line_starting(self, prefix: str, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line
        raise RuntimeError(f"the emulator printed no {prefix!r} line")

    def command(self, line: str, answer: str) -> str:
        self.process.stdin.write(line + "\n")
        return self._line_starting(answer)

    def state(self) -> dict:
        return json.loads(self.command("state", "{"))

    def pull_cable(self) -> None:
        """SIGKILL: the board vanishes mid-stream, nothing is cleaned up."""
        self.process.kill()
        self.process.wait(5)

    def quit(self) -> None:
        if self.process.poll() is None:
            self.process.stdin.write("quit\n")
            self.process.stdin.flush()
            self.process.wait(10)


class ServerOnEmulator:
    """A server on the board emulator at ``<data_dir>/ttyAMOS``, started once the robot's
    link is up. :meth:`replug` puts a new board on the same link, as when the cable of one
    pulled with :meth:`EmulatorProcess.pull_cable` is plugged back in."""

    def __init__(self, data_dir: Path):
        self.link = data_dir / "ttyAMOS"
        self.emulator = EmulatorProcess("--link", str(self.link))
        self.server = LiveServer(data_dir, "--backend", "mboard", "--device", str(self.link))

    def start(self) -> ServerOnEmulator:
        self.server.start()
        with self.server.client() as api:
            if not wait_for(lambda: api.get("/api/health").json()["connected"], bool):
                raise RuntimeError(f"the server does not reach the emulator:\n{self.server.output()}")
        return self

    def replug(self) -> EmulatorProcess:
        self.emulator = EmulatorProcess("--link", str(self.link))
        return self.emulator

    def close(self) -> None:
        self.server.kill()
        self.emulator.quit()
