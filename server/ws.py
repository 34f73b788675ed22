"""WebSocket ``/ws``: telemetry frames out, commands in (docs/api.md, "WebSocket `/ws`").

One broadcaster task samples the session's latest update at the telemetry rate (a steady
stream even when the loop runs slower or is paused) and serialises each update once; each client holds at most one pending frame, overwritten by the next
(stale frames dropped), so a slow or stalled client never slows the loop or the others.
Commands ``{"cmd": ..., ...}`` are validated with server.schemas.WsCommand and answered
with an ack or an error carrying the HTTP status the same REST call would get.
"""

from __future__ import annotations

import asyncio
import collections
import json
import logging

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import TypeAdapter, ValidationError

from server.api.deps import COMMAND_TIMEOUT_S, token_ok
from server.schemas import (
    WsAck, WsCommand, WsError, WsSetCpg, WsSetDamage, WsSetDrive, WsSetGait, WsSetNetwork, WsSetSpeed, WsSimple,
)
from server.robot_process import RemoteCommand, RobotProcess
from server.session import CommandError

log = logging.getLogger(__name__)
router = APIRouter()
_commands = TypeAdapter(WsCommand)


class _Client:
    """Outgoing side of one connection: replies are queued, frames replace each other."""

    MAX_REPLIES = 100

    def __init__(self) -> None:
        self.frame: str | None = None
        self.replies: collections.deque[str] = collections.deque(maxlen=self.MAX_REPLIES)
        self.wake = asyncio.Event()
        self.frames_sent = 0

    def offer_frame(self, text: str) -> None:
        self.frame = text
        self.wake.set()

    def reply(self, message: WsAck | WsError) -> None:
        self.replies.append(message.model_dump_json())
        self.wake.set()

    async def send_forever(self, ws: WebSocket) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            while self.replies:
                await ws.send_text(self.replies.popleft())
            if self.frame is not None:
                text, self.frame = self.frame, None
                await ws.send_text(text)
                self.frames_sent += 1


class Telemetry:
    """Fans the session's frames out to every connected client at ``rate_hz``."""

    def __init__(self, session: RobotProcess, rate_hz: float):
        self.session = session
        self.period_s = 1.0 / rate_hz
        self.clients: set[_Client] = set()
        self._task: asyncio.Task | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._broadcast(), name="telemetry")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass

    async def _broadcast(self) -> None:
        loop = asyncio.get_running_loop()
        last, text = None, None
        deadline = loop.time()
        while True:
            deadline = max(deadline + self.period_s, loop.time())
            await asyncio.sleep(deadline - loop.time())
            if not self.clients:
                continue
            snapshot = self.session.latest
            if snapshot is not last:
                # Serialised once per update, whatever the number of clients.
                last = snapshot
                try:
                    text = snapshot.frame(self.session.loop_summary()).model_dump_json()
                except Exception:  # noqa: BLE001 - a bad frame is logged, the stream goes on
                    log.exception("could not serialise a telemetry frame")
                    text = None
            if text is None:
                continue
            # Every tick, new update or not: a steady telemetry rate (``step`` tells repeats).
            for client in self.clients:
                client.offer_frame(text)


def session_command(session: RobotProcess, cmd: WsCommand) -> RemoteCommand:
    """The session command a WebSocket message asks for (same as its REST twin)."""
    if isinstance(cmd, WsSetCpg):
        return session.cmd_set_cpg(cmd.id, cmd.period, cmd.sets_period, cmd.synchronized)
    if isinstance(cmd, WsSetNetwork):
        return session.cmd_set_network(cmd.cpgs)
    if isinstance(cmd, WsSetGait):
        return session.cmd_set_gait(cmd.gait)
    if isinstance(cmd, WsSetDamage):
        return session.cmd_set_damage(cmd.leg, cmd.mode)
    if isinstance(cmd, WsSetDrive):
        return session.cmd_set_drive(cmd.direction)
    if isinstance(cmd, WsSetSpeed):
        return session.cmd_set_speed(cmd.speed)
    assert isinstance(cmd, WsSimple)
    return {
        "start": session.cmd_start,
        "pause": session.cmd_pause,
        "reset": session.cmd_reset,
        "estop": session.cmd_estop,
        "clear_estop": session.cmd_clear_estop,
    }[cmd.cmd]()


def _peek(text: str, key: str):
    try:
        value = json.loads(text).get(key)
    except (ValueError, AttributeError, RecursionError):  # not JSON, not an object, nested too deep
        return None
    return value if isinstance(value, (str, int)) and not isinstance(value, bool) else None


async def _handle(ws_text: str, session: RobotProcess, authorized: bool) -> WsAck | WsError:
    try:
        cmd = _commands.validate_json(ws_text)
    except ValidationError as e:
        tag = _peek(ws_text, "cmd")
        errors = e.errors(include_url=False, include_context=False, include_input=False)
        for err in errors:
            # The union puts the command's name first in loc; keep just the field.
            if err["loc"][:1] == (tag,):
                err["loc"] = err["loc"][1:]
        return WsError(cmd=tag, ref=_peek(ws_text, "ref"), status=422, detail=errors)
    if not authorized:
        return WsError(cmd=cmd.cmd, ref=cmd.ref, status=401,
                       detail="this server needs its token: connect to /ws?token=<token>")
    future = session.submit(session_command(session, cmd))
    try:
        detail = await asyncio.wait_for(asyncio.wrap_future(future), COMMAND_TIMEOUT_S)
    except CommandError as e:
        return WsError(cmd=cmd.cmd, ref=cmd.ref, status=e.status, detail=e.detail)
    except asyncio.TimeoutError:
        future.cancel()
        return WsError(cmd=cmd.cmd, ref=cmd.ref, status=503, detail="the control loop did not answer in time")
    return WsAck(cmd=cmd.cmd, ref=cmd.ref, detail=detail)


#: WebSocket subprotocol carrying the token (``bearer.<token>``), kept out of URLs and logs.
TOKEN_SUBPROTOCOL = "bearer."


@router.websocket("/ws")
async def telemetry_socket(ws: WebSocket, token: str | None = None) -> None:
    """The token comes as the subprotocol ``bearer.<token>`` (``new WebSocket(url,
    ["bearer." + token])``) or, as before, in ``?token=`` (redacted from the logs)."""
    app = ws.app
    settings = app.state.settings
    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith(TOKEN_SUBPROTOCOL)]
    if offered:
        token = offered[0].removeprefix(TOKEN_SUBPROTOCOL)
    authorized = token_ok(settings.token, token)
    session: RobotProcess = app.state.session
    telemetry: Telemetry = app.state.telemetry
    # A browser drops a connection whose answer names none of the subprotocols it offered.
    await ws.accept(subprotocol=offered[0] if offered else None)
    client = _Client()
    telemetry.clients.add(client)
    sender = asyncio.create_task(client.send_forever(ws))
    try:
        while True:
            receive = asyncio.create_task(ws.receive())
            done, _ = await asyncio.wait({receive, sender}, return_when=asyncio.FIRST_COMPLETED)
            if sender in done:
                receive.cancel()
                break
            message = receive.result()
            if message["type"] == "websocket.disconnect":
                break
            text = message.get("text")
            if text is None:
                client.reply(WsError(status=422, detail="send commands as JSON text messages"))
                continue
            client.reply(await _handle(text, session, authorized))
    except WebSocketDisconnect:
        pass
    finally:
        telemetry.clients.discard(client)
        sender.cancel()
        try:
            await sender
        except (asyncio.CancelledError, Exception):  # noqa: BLE001 - the connection is gone anyway
            pass
