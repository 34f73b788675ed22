"""``hexapod-cpg serve``: the control server (docs/api.md)."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from pydantic import ValidationError

from server.settings import Settings


def _speed(text: str) -> float | None:
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speed takes a factor or 'max', not {text!r}") from None
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "serve", help="run the control server (REST, WebSocket, dashboard, 3D view)",
        description="Run the robot's control loop with the REST API and WebSocket telemetry on --port "
                    "(dashboard at /, API docs at /docs) and the viser 3D view on --viser-port. "
                    "Starts paused; see docs/api.md.")
    p.add_argument("--backend", choices=("sim", "mboard"), default="sim", help="simulator or the real robot")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback; others need --token)")
    p.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    p.add_argument("--viser-port", type=int, default=8080, help="3D view port (default 8080)")
    p.add_argument("--viser-host", default="127.0.0.1",
                   help="address of the 3D view (default loopback; it has no authentication, view only)")
    p.add_argument("--no-viser", action="store_true", help="run without the 3D view")
    p.add_argument("--device", help="serial port of the MBoard (mboard backend)")
    p.add_argument("--token", help="secret every mutation must carry (Authorization: Bearer; WebSocket subprotocol bearer.<token> or /ws?token=)")
    p.add_argument("--rate", type=float, default=20.0, help="controller updates per second of robot time (default 20)")
    p.add_argument("--speed", type=_speed, default=1.0, help="simulator time factor, or 'max' (default 1)")
    p.add_argument("--telemetry-hz", type=float, default=30.0, help="WebSocket and 3D frame rate (default 30)")
    p.add_argument("--data-dir", type=Path, default=Path("data"), help="experiments and recordings (default ./data)")
    p.add_argument("--max-db-mb", type=float, default=None,
                   help="largest the database may grow, MB (default: as far as the disk allows)")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    p.add_argument("--engine", choices=("pybullet", "mujoco"), default="pybullet",
                   help="simulator: physics engine (default pybullet; docs/simulation.md)")
    p.add_argument("--physics-dt", type=float, default=None,
                   help="simulator: physics step, s (default: the engine's converged step)")
    p.add_argument("--solver-iterations", type=int, default=None,
                   help="simulator: constraint solver iterations per physics step (default: the engine's)")
    p.add_argument("--cpgs", type=int, choices=(1, 3, 6), default=3, help="CPGs at start (default 3)")
    p.add_argument("--experiment-workers", type=int, default=1, help="worker processes per experiment job")
    p.add_argument("--allow-origin", action="append", default=[],
                   help="extra browser origin allowed to drive the robot (REST mutations, WebSocket)")
    p.add_argument("--allow-host", action="append", default=[],
                   help="extra Host name the server answers to besides loopback and --host ('*': any)")
    p.add_argument("--log-level", default="info", choices=("debug", "info", "warning", "error"),
                   help="server log detail (default info)")
    p.set_defaults(func=run)


def settings_from_args(args: argparse.Namespace) -> Settings:
    return Settings(
        backend=args.backend, host=args.host, port=args.port,
        viser_port=None if args.no_viser else args.viser_port, viser_host=args.viser_host, device=args.device, token=args.token,
        rate_hz=args.rate, speed=args.speed, telemetry_hz=args.telemetry_hz, data_dir=args.data_dir,
        max_db_mb=args.max_db_mb,
        seed=args.seed, engine=args.engine, physics_dt_s=args.physics_dt, solver_iterations=args.solver_iterations,
        n_cpgs=args.cpgs, experiment_workers=args.experiment_workers,
        allowed_origins=tuple(args.allow_origin), allowed_hosts=tuple(args.allow_host),
    )


def run(args: argparse.Namespace) -> int:
    try:
        settings = settings_from_args(args)
    except ValidationError as e:
        for err in e.errors():
            field = ".".join(map(str, err["loc"])) or "settings"
            print(f"hexapod-cpg serve: {field}: {err['msg']}", file=sys.stderr)
        return 2
    import uvicorn

    from server.app import create_app

    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    _raise_priority()
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level=args.log_level)
    return 0


#: Nice value of the server (the web side): the e-stop and the telemetry go through it, so it
#: comes before batch work on a busy machine. The robot process raises itself further, job
#: processes lower themselves (server.jobs.JOB_NICE).
SERVER_NICE = -5


def _raise_priority() -> None:
    """Linux, with the privilege (else the server runs at normal priority)."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, SERVER_NICE)
    except (AttributeError, OSError) as e:
        logging.getLogger(__name__).info("server at normal priority (%s)", e)
