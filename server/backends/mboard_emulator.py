"""The MBoard's side of the serial link, for tests and demos without hardware.

:class:`BoardEmulator` is the board (amosii.md §8): it takes the byte stream the driver writes,
decodes motor frames into servo bytes, commands and joint angles, and answers each sensor
request with plausible bytes (a foot is on the ground while its CTr is in stance). It can be
told to go silent, to answer with garbage, or to prefix the next reply with stray bytes.

:class:`EmulatorLink` serves it on a pseudo-terminal (the slave path, optionally behind a
stable symlink so a "replug" can be followed) or on loopback TCP (``socket://127.0.0.1:port``),
and can drop and restore the link like an unplugged cable.

``hexapod-cpg mboard-emulator`` runs both and takes commands on stdin (see ``COMMANDS``).
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import select
import signal
import socket
import sys
import threading
import tty
from pathlib import Path
from typing import Callable

import numpy as np

from controller.layout import CTR, LEGS, commands_to_joint_angles, standing_commands
from server.backends.mboard_protocol import (
    FOOT_CHANNELS,
    MOTOR_FRAME_LEN,
    MOTOR_FRAME_START,
    N_CHANNELS,
    SENSOR_CHANNELS,
    SENSOR_REPLY_LEN,
    SENSOR_REQUEST_START,
    SYNC,
    UNUSED_CHANNEL_BYTE,
    commands_from_channels,
    foot_raw_for,
    sensor_reply,
)

MODES = ("normal", "silent", "garbage")
#: A foot touches the ground while its CTr command is within this of the stance command
#: (about 1.5°, two servo-byte steps: more than the byte quantisation, less than any lift).
CTR_STANCE_TOLERANCE = 0.02
_STANCE_CTR = standing_commands()[CTR]
#: Idle readings of the other sensors: nothing in front, level, room light.
_IDLE_RAW = {"ultrasonic": 30, "inclinometer": UNUSED_CHANNEL_BYTE, "light": 150, "infrared": 20, "current": 40}


class BoardEmulator:
    """The board: bytes in, reply bytes out (thread-safe)."""

    def __init__(self, seed: int = 0):
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self.channels = np.full(N_CHANNELS, UNUSED_CHANNEL_BYTE, dtype=np.uint8)
        """Servo bytes of the last accepted motor frame, channel 1 first."""
        self.mode = "normal"
        self.frames = 0
        self.requests = 0
        self.rejected_frames = 0
        self._frame: bytearray | None = None  # a motor frame being collected
        self._stray_bytes = 0
        self._motion = 0.0  # servo bytes moved by the last frame, drives the current sensor

    # --- control -------------------------------------------------------------------------

    def set_mode(self, mode: str) -> None:
        """``normal``; ``silent``: ignore everything (a hung board); ``garbage``: answer every
        request with random bytes."""
        if mode not in MODES:
            raise ValueError(f"mode: one of {', '.join(MODES)}, got {mode!r}")
        with self._lock:
            self.mode = mode

    def glitch(self, n_bytes: int) -> None:
        """Prefix the next reply with ``n_bytes`` stray nonzero bytes (puts it out of step)."""
        if n_bytes < 1:
            raise ValueError(f"glitch: needs at least 1 byte, got {n_bytes}")
        with self._lock:
            self._stray_bytes = n_bytes

    # --- decoded state -------------------------------------------------------------------

    @property
    def commands(self) -> np.ndarray:
        """The 19 commands the last motor frame carried (to one servo byte)."""
        return commands_from_channels(self.channels)

    @property
    def joint_angles(self) -> np.ndarray:
        """19 servo target angles (rad, URDF joint frame) of the last motor frame."""
        return commands_to_joint_angles(self.commands)

    @property
    def feet_on_ground(self) -> np.ndarray:
        """6 bools, LEGS order: the CTr is in stance."""
        return self.commands[CTR] <= _STANCE_CTR + CTR_STANCE_TOLERANCE

    def state(self) -> dict:
        return {
            "mode": self.mode, "frames": self.frames, "requests": self.requests,
            "rejected_frames": self.rejected_frames,
            "channels": self.channels.tolist(),
            "joint_angles_rad": self.joint_angles.round(4).tolist(),
            "feet_on_ground": dict(zip(LEGS, map(bool, self.feet_on_ground))),
        }

    # --- the wire ------------------------------------------------------------------------

    def receive(self, data: bytes) -> bytes:
        """Consume bytes from the driver; return what the board sends back."""
        out = bytearray()
        with self._lock:
            if self.mode == "silent":
                return b""
            for byte in data:
                if self._frame is not None:
                    self._frame.append(byte)
                    if len(self._frame) == MOTOR_FRAME_LEN - 1:
                        self._accept_frame(self._frame)
                        self._frame = None
                    elif byte == SYNC:
                        # A sync byte inside the servo bytes: we were out of step; drop it.
                        self.rejected_frames += 1
                        self._frame = None
                elif byte == MOTOR_FRAME_START:
                    self._frame = bytearray()
                elif byte == SENSOR_REQUEST_START:
                    out += self._reply()
                # Anything else between frames (the request's padding 0x00) is ignored.
        return bytes(out)

    def _accept_frame(self, body: bytearray) -> None:
        if body[-1] != SYNC:
            self.rejected_frames += 1
            return
        new = np.frombuffer(bytes(body[:N_CHANNELS]), dtype=np.uint8)
        self._motion = float(np.abs(new.astype(int) - self.channels.astype(int)).sum())
        self.channels = new.copy()
        self.frames += 1

    def _reply(self) -> bytes:
        self.requests += 1
        if self.mode == "garbage":
            # Random length, no sync byte: short or out of step, never valid.
            return self._rng.integers(1, 256, self._rng.integers(1, 2 * SENSOR_REPLY_LEN)).astype(np.uint8).tobytes()
        stray = self._rng.integers(1, 256, self._stray_bytes).astype(np.uint8).tobytes()
        self._stray_bytes = 0
        return stray + sensor_reply(self._sensor_raw())

    def _sensor_raw(self) -> np.ndarray:
        raw = np.full(N_CHANNELS, UNUSED_CHANNEL_BYTE, dtype=float)
        for name, channel in SENSOR_CHANNELS.items():
            kind = name.split("_")[0]
            if kind != "foot":
                raw[channel - 1] = _IDLE_RAW[kind]
        # The servos draw more current the further they were sent by the last frame.
        raw[SENSOR_CHANNELS["current"] - 1] += min(200.0, self._motion / 4.0)
        on = self.feet_on_ground
        foot = np.where(on, self._rng.uniform(0.9, 1.0, 6), self._rng.uniform(0.0, 0.1, 6))
        raw[FOOT_CHANNELS - 1] = foot_raw_for(foot)
        raw += self._rng.integers(-2, 3, N_CHANNELS)
        # Data bytes stay nonzero so a reply's only 0 is its sync byte.
        return np.clip(np.rint(raw), 1, 255)


class EmulatorLink:
    """Serve a :class:`BoardEmulator` on a pty or loopback TCP, with unplug/replug.

    One I/O thread owns every descriptor; control calls are run by it between reads."""

    def __init__(self, board: BoardEmulator, *, tcp_port: int | None = None, link_path: str | Path | None = None):
        if tcp_port is not None and link_path is not None:
            raise ValueError("link_path: only for a pty, not with tcp_port")
        self.board = board
        self.tcp = tcp_port is not None
        self._tcp_port = tcp_port or 0
        self.link_path = None if link_path is None else Path(link_path)
        self.slave_path: str | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._listener: socket.socket | None = None
        self._client: socket.socket | None = None
        self._calls: queue.SimpleQueue[tuple[Callable[[], None], threading.Event]] = queue.SimpleQueue()
        self._wake_r, self._wake_w = os.pipe()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._restore_timer: threading.Timer | None = None

    @property
    def plugged(self) -> bool:
        return self._master is not None or self._listener is not None

    @property
    def url(self) -> str:
        """What to give the driver as its device."""
        if self.tcp:
            return f"socket://127.0.0.1:{self._tcp_port}"
        return str(self.link_path) if self.link_path is not None else str(self.slave_path)

    def start(self) -> str:
        self._plug()
        self._thread = threading.Thread(target=self._serve, name="mboard-emulator", daemon=True)
        self._thread.start()
        return self.url

    def unplug(self, restore_after_s: float | None = None) -> None:
        """Drop the link like a pulled cable; plug it back after ``restore_after_s`` if given."""
        self._call(self._unplug)
        if restore_after_s is not None:
            self._restore_timer = threading.Timer(restore_after_s, self.replug)
            self._restore_timer.daemon = True
            self._restore_timer.start()

    def replug(self) -> None:
        self._call(self._plug)

    def close(self) -> None:
        if self._restore_timer is not None:
            self._restore_timer.cancel()
        if self._thread is not None:
            self._call(self._unplug)
            self._stop.set()
            os.write(self._wake_w, b"x")
            self._thread.join()
        else:
            self._unplug()
        os.close(self._wake_r)
        os.close(self._wake_w)

    # --- I/O thread ----------------------------------------------------------------------

    def _call(self, fn: Callable[[], None]) -> None:
        if self._thread is None or not self._thread.is_alive():
            fn()
            return
        done = threading.Event()
        self._calls.put((fn, done))
        os.write(self._wake_w, b"x")
        done.wait()

    def _plug(self) -> None:
        if self.plugged:
            return
        if self.tcp:
            listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind(("127.0.0.1", self._tcp_port))
            listener.listen(1)
            self._tcp_port = listener.getsockname()[1]
            self._listener = listener
            return
        self._master, self._slave = os.openpty()
        # Raw before anyone opens it: a cooked slave would echo the driver's bytes back.
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.slave_path = os.ttyname(self._slave)
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.slave_path)
            os.replace(tmp, self.link_path)

    def _unplug(self) -> None:
        for sock in (self._client, self._listener):
            if sock is not None:
                sock.close()
        self._client = self._listener = None
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._master = self._slave = None
        if self.link_path is not None:
            # The device node disappears with the cable.
            self.link_path.unlink(missing_ok=True)

    def _serve(self) -> None:
        while not self._stop.is_set():
            sources = [self._wake_r] + [x for x in (self._master, self._listener, self._client) if x is not None]
            readable, _, _ = select.select(sources, [], [])
            if self._wake_r in readable:
                os.read(self._wake_r, 64)
                while not self._calls.empty():
                    fn, done = self._calls.get()
                    try:
                        fn()
                    finally:
                        done.set()
                continue  # the descriptors may have changed
            if self._listener is not None and self._listener in readable:
                if self._client is not None:
                    self._client.close()  # the driver reconnected: the old connection is dead
                self._client, _ = self._listener.accept()
                self._client.setblocking(False)
            if self._client is not None and self._client in readable:
                self._serve_socket()
            if self._master is not None and self._master in readable:
                self._serve_pty()

    def _serve_pty(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except BlockingIOError:
            return
        reply = self.board.receive(data)
        if reply:
            try:
                os.write(self._master, reply)
            except BlockingIOError:
                pass  # the driver is not reading: a real UART would overrun too

    def _serve_socket(self) -> None:
        try:
            data = self._client.recv(4096)
        except (BlockingIOError, ConnectionError):
            data = b""
        if not data:
            self._client.close()
            self._client = None
            return
        reply = self.board.receive(data)
        if reply:
            try:
                self._client.sendall(reply)
            except OSError:
                self._client.close()
                self._client = None


# --- CLI ---------------------------------------------------------------------------------

COMMANDS = """commands on stdin, one per line:
  normal | silent | garbage   answer normally, not at all, or with garbage
  glitch N                    prefix the next reply with N stray bytes
  unplug [SECONDS]            drop the link (and plug it back after SECONDS)
  replug                      plug the link back
  state                       print the decoded state as one JSON line
  quit"""


def handle_command(link: EmulatorLink, line: str) -> str | None:
    """Run one stdin command; return the line to print (None for quit)."""
    words = line.split()
    if not words:
        return ""
    verb, args = words[0], words[1:]
    try:
        if verb in MODES:
            link.board.set_mode(verb)
            return f"mode {verb}"
        if verb == "glitch":
            link.board.glitch(int(args[0]) if args else 8)
            return "glitch"
        if verb == "unplug":
            link.unplug(float(args[0]) if args else None)
            return "unplugged"
        if verb == "replug":
            link.replug()
            return f"device {link.url}"
        if verb == "state":
            return json.dumps(link.board.state())
        if verb == "quit":
            return None
    except (ValueError, OSError) as e:
        return f"error: {verb}: {e}"
    return f"error: unknown command {verb!r}"


def run(args: argparse.Namespace) -> int:
    # SIGTERM (kill, a test's teardown) unwinds like Ctrl-C, so the symlink is removed.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    board = BoardEmulator(seed=args.seed)
    link = EmulatorLink(board, tcp_port=args.tcp, link_path=args.link)
    print(f"device {link.start()}", flush=True)
    if link.slave_path is not None and link.link_path is not None:
        print(f"pty {link.slave_path}", flush=True)
    try:
        for line in sys.stdin:
            reply = handle_command(link, line)
            if reply is None:
                break
            if reply:
                print(reply, flush=True)
        else:
            # stdin closed (run in the background): serve until interrupted.
            threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        link.close()
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "mboard-emulator",
        help="emulate the AMOSII MBoard on a pty or loopback TCP (for tests and demos)",
        description="Serve the board's side of the MBoard protocol (amosii.md §8). Prints "
                    "'device <path or URL>' to pass to 'serve --backend mboard --device'.",
        epilog=COMMANDS, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tcp", type=int, metavar="PORT", default=None,
                   help="listen on 127.0.0.1:PORT instead of a pty (0 = any free port)")
    p.add_argument("--link", metavar="PATH", default=None,
                   help="keep a symlink to the pty here (stable across unplug/replug)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.set_defaults(func=run)
