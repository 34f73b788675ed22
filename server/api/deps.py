"""Shared dependencies of the routers: the session, the token check, running a command.

Every dependency is ``async``: FastAPI would run a plain ``def`` in its thread pool, and
a command (the e-stop too) would wait for a free thread before it is even sent."""

from __future__ import annotations

import asyncio
import secrets

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.robot_process import RemoteCommand, RobotProcess
from server.session import CommandError

#: How long a request waits for the loop thread to apply its command.
COMMAND_TIMEOUT_S = 5.0

#: OpenAPI responses of every mutation.
MUTATION_RESPONSES = {401: {"description": "the server has a token and the request does not carry it"}}

_bearer = HTTPBearer(auto_error=False, description="The server's --token, when it has one.")


async def get_session(request: Request) -> RobotProcess:
    return request.app.state.session


def token_ok(expected: str | None, given: str | None) -> bool:
    """True when no token is configured or ``given`` matches it (constant time)."""
    if expected is None:
        return True
    return given is not None and secrets.compare_digest(given.encode(), expected.encode())


async def require_token(request: Request, credentials: HTTPAuthorizationCredentials | None = Depends(_bearer)) -> None:
    """Every mutation needs ``Authorization: Bearer <token>`` when the server has a token."""
    expected = request.app.state.settings.token
    if not token_ok(expected, credentials.credentials if credentials else None):
        raise HTTPException(401, "this server needs its token: Authorization: Bearer <token>",
                            headers={"WWW-Authenticate": "Bearer"})


async def run_command(session: RobotProcess, command: RemoteCommand) -> str:
    """Send a command to the loop and wait for its outcome; refusals become 4xx."""
    future = session.submit(command)
    try:
        return await asyncio.wait_for(asyncio.wrap_future(future), COMMAND_TIMEOUT_S)
    except CommandError as e:
        raise HTTPException(e.status, e.detail) from None
    except asyncio.TimeoutError:
        future.cancel()
        raise HTTPException(503, "the control loop did not answer in time") from None
