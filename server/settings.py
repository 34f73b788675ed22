"""Server settings: one object built from the ``serve`` flags (docs/api.md, "Control server API")."""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


def is_loopback(host: str) -> bool:
    """True for addresses that only this machine can reach."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Settings(BaseModel):
    model_config = ConfigDict(frozen=True)

    backend: Literal["sim", "mboard"] = "sim"
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    viser_port: int | None = Field(default=8080, ge=0, le=65535)
    """None turns the 3D view off."""
    viser_host: str = "127.0.0.1"
    """Address of the 3D view: loopback unless asked (viser has no authentication; it is a
    view only, but it shows the robot to whoever reaches it)."""
    device: str | None = None
    """Serial port of the MBoard."""
    token: str | None = Field(default=None, min_length=8)
    """Required for every mutation when set; required to bind a non-loopback host."""
    rate_hz: float = Field(default=20.0, ge=1, le=1000)
    """Controller updates per second of robot time (amosii.md §10: 20 Hz)."""
    speed: float | None = Field(default=1.0, ge=0.01, le=1000)
    """Wall-clock speed factor of the simulator; None = as fast as possible."""
    telemetry_hz: float = Field(default=30.0, gt=0, le=200)
    """Frames per second sent to each WebSocket client and the 3D view."""
    data_dir: Path = Path("data")
    max_db_mb: float | None = Field(default=None, gt=0)
    """The database never grows past this (writes beyond fail as on a full disk); None = the disk."""
    seed: int = 0
    engine: Literal["pybullet", "mujoco"] = "pybullet"
    """The simulator's physics engine (server.backends.simulation.ENGINES)."""
    physics_dt_s: float | None = Field(default=None, gt=0, le=0.05)
    solver_iterations: int | None = Field(default=None, ge=1, le=10000)
    """The simulator's numerics; None = the engine's converged defaults (docs/simulation.md)."""
    n_cpgs: Literal[1, 3, 6] = 3
    experiment_workers: int | None = Field(default=1, ge=1)
    """Worker processes per experiment job (None = the experiment's default)."""
    allowed_origins: tuple[str, ...] = ()
    """Extra browser origins allowed (REST mutations, /ws) besides the server's own."""
    allowed_hosts: tuple[str, ...] = ()
    """Host names answered besides loopback and the bound address ("*" = any; server.guard)."""

    @model_validator(mode="after")
    def _check(self) -> Settings:
        if not is_loopback(self.host) and not self.token:
            raise ValueError(f"binding {self.host} (not loopback) needs a token (--token)")
        if self.backend == "mboard" and not self.device:
            raise ValueError("the mboard backend needs --device")
        if self.physics_dt_s is not None:
            from server.backends.simulation import resolve_timing

            resolve_timing(1.0 / self.rate_hz, self.physics_dt_s, self.physics_dt_s)  # ValueError naming it
        return self

    @property
    def target_wall_hz(self) -> float | None:
        """Updates per wall-clock second the loop paces to; None = unpaced.

        The real robot always runs in real time."""
        if self.backend != "sim":
            return self.rate_hz
        return None if self.speed is None else self.rate_hz * self.speed
