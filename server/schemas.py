"""Every request, response and telemetry-frame model of the control server (docs/api.md).

The one schema module of design.md: the REST routers, the WebSocket handler and the
dashboard all read these names. Units are SI and radians unless a name says otherwise
(``heading_change_deg``); axes follow ROS REP 103 (x forward at reset, y left, z up, yaw
counter-clockwise).
"""

from __future__ import annotations

import enum
import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from controller import GAIT_NAMES
from controller.layout import LEGS, MOTOR_NAMES
from server.backends.base import LegDamage

#: A CPG period (amosii.md §1: at most 10); ``None`` means no control, i.e. chaos.
Period = Annotated[int, Field(ge=1, le=10)]


class Role(str, enum.Enum):
    MASTER = "master"
    CLIENT = "client"


class Direction(str, enum.Enum):
    """Walking direction, set through the VRN side inputs (amosii.md §3)."""

    FORWARD = "forward"
    BACKWARD = "backward"
    LEFT = "left"
    RIGHT = "right"


class Gait(str, enum.Enum):
    """The five controlled gaits and chaos (amosii.md §4)."""

    SLOW_WAVE = "slow_wave"
    FAST_WAVE = "fast_wave"
    TRANSITION = "transition"
    TETRAPOD = "tetrapod"
    TRIPOD = "tripod"
    CHAOS = "chaos"


#: CPG period of each gait (amosii.md §4: P = 4 tripod, 5 tetrapod, 6 transition, 8 fast
#: wave, 9 slow wave); chaos = no control.
GAIT_PERIODS: dict[Gait, int | None] = {Gait(name): p for p, name in GAIT_NAMES.items()} | {Gait.CHAOS: None}

DamageMode = LegDamage


class Strict(BaseModel):
    """Request bodies: unknown fields are an error (422 naming the field). Their numbers and
    booleans take JSON numbers and booleans only (``SInt``, ``SBool``, ``JsonNumber``): no
    ``true`` for a number, no ``"yes"`` for a boolean, no ``"2"`` for 2; ``5.0`` is the
    integer 5, as in JSON Schema."""

    model_config = ConfigDict(extra="forbid")


def _json_number(value: Any) -> Any:
    if isinstance(value, (bool, str)):
        raise ValueError("must be a JSON number")
    return value


JsonNumber = BeforeValidator(_json_number)
"""After the field's constraints (``Annotated[int, Field(ge=1), JsonNumber]``): before them
the schema loses them."""
SInt = Annotated[int, JsonNumber]
SBool = Annotated[bool, Field(strict=True)]


def _finite(value: Any) -> Any:
    """No Infinity or NaN anywhere inside (Python's JSON parser takes them, and 1e999)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError("numbers must be finite (no Infinity, NaN or 1e999)")
    if isinstance(value, dict):
        for item in value.values():
            _finite(item)
    elif isinstance(value, list):
        for item in value:
            _finite(item)
    return value


JobSettings = Annotated[dict[str, Any], AfterValidator(_finite)]
"""Settings of a job: checked field by field by the job's own module, finite here."""


# --- requests --------------------------------------------------------------------------


class CpgPatch(Strict):
    """``PATCH /api/cpgs/{id}``. An absent field is left as it is; ``period: null`` = chaos."""

    model_config = ConfigDict(json_schema_extra={"minProperties": 1})

    period: Annotated[Period, JsonNumber] | None = None
    synchronized: SBool = None  # type: ignore[assignment]  # absent: left as it is; null is refused

    @model_validator(mode="after")
    def _not_empty(self) -> CpgPatch:
        if not self.model_fields_set & {"period", "synchronized"}:
            raise ValueError("give period and/or synchronized")
        return self

    @property
    def sets_period(self) -> bool:
        return "period" in self.model_fields_set


class NetworkPut(Strict):
    """``PUT /api/network``: how many CPGs drive the legs (amosii.md §5)."""

    cpgs: Annotated[Literal[1, 3, 6], JsonNumber]


class GaitPost(Strict):
    """``POST /api/gait``: every CPG to the gait's period, clients synchronized."""

    gait: Gait


class DamagePut(Strict):
    """``PUT /api/legs/{leg}/damage``."""

    mode: DamageMode


class DrivePut(Strict):
    """``PUT /api/drive``."""

    direction: Direction


class SpeedPut(Strict):
    """``PUT /api/speed``: the simulator's wall-clock speed factor, live."""

    speed: Annotated[float, Field(ge=0.01, le=1000), JsonNumber] | None
    """None = as fast as possible."""


class ExperimentName(str, enum.Enum):
    FIG10 = "fig10"
    FIG12 = "fig12"
    FIG13 = "fig13"
    GAITS = "gaits"
    CUSTOM = "custom"


class ExperimentCreate(BaseModel):
    """``POST /api/experiments``. Fields beyond name/trials/seed/settings are custom
    settings too and are merged into ``settings``."""

    model_config = ConfigDict(extra="allow")

    name: ExperimentName
    trials: SInt = Field(default=3, ge=1, le=100)
    seed: SInt = Field(default=0, ge=0, le=2**31 - 1)
    settings: JobSettings = Field(default_factory=dict)

    def all_settings(self) -> dict[str, Any]:
        return _finite({**self.settings, **(self.model_extra or {})})


class RecordingCreate(Strict):
    """``POST /api/recordings``: record the telemetry stream (every controller update)."""

    name: str | None = Field(default=None, max_length=100)
    max_duration_s: Annotated[float, Field(gt=0, le=86400), JsonNumber] | None = None
    """Stop by itself after this much robot time."""


# --- state -----------------------------------------------------------------------------


class Pose(BaseModel):
    """Body pose, m and rad (REP 103, world frame at reset)."""

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


class OdometryState(BaseModel):
    distance_m: float
    """Along the heading at reset."""
    lateral_deviation_m: float
    """Positive = left of the straight line through the start along the heading at reset."""
    heading_change_deg: float
    """Positive = turned left."""
    arrived: bool
    """Advanced the target distance (2 m, as in the paper) along the line."""
    deviation_at_target_m: float | None = None
    """Lateral deviation where the target distance was reached (the paper's measure)."""
    fallen: bool = False
    stalled: bool = False
    """Stopped making progress before the target distance ("did not arrive")."""


class CpgState(BaseModel):
    id: int
    role: Role
    legs: list[str]
    period: int | None
    """The CPG's own period; None = chaos (no control)."""
    synchronized: bool
    effective_period: int | None
    """The period it oscillates with: the master's while synchronized."""
    gait: str | None
    """Gait name of the effective period (chaos when None; null for periods without one)."""
    mu: float
    output: list[float] = Field(min_length=2, max_length=2)
    converged: bool


class LegState(BaseModel):
    damage: DamageMode | None
    contact: bool | None
    """None when the backend cannot measure it."""


class LoopStats(BaseModel):
    target_hz: float | None
    """Controller updates per wall-clock second aimed at; None = as fast as possible."""
    rate_hz: float
    """Achieved over the last 50 updates (server.session.LoopStats)."""
    jitter_ms_p50: float
    jitter_ms_p99: float
    overruns: int
    """Updates that started more than one period late."""
    updates: int
    errors: int
    """Updates that raised (logged; the loop went on)."""
    frames_dropped: int = 0
    """Updates the web side never received because it fell behind the robot process
    (server.robot_process): not in telemetry nor in recordings."""


class State(BaseModel):
    """``GET /api/state``."""

    t: float
    """Robot time since reset, s."""
    step: int
    running: bool
    estop: bool
    connected: bool
    link_lost: bool = False
    """The link to the robot was lost while it walked, so the session paused itself (and
    stays paused when the link is back: start again); cleared by start."""
    backend: str
    network: int
    drive: Direction
    cpgs: list[CpgState]
    legs: dict[str, LegState]
    pose: Pose | None
    """None when the backend cannot measure it."""
    odometry: OdometryState | None
    loop: LoopStats
    foot_sensors: list[float] | None
    """6 foot-sensor values, 0 (off ground) .. 1 (on ground), LEGS order; None when not measured."""
    sensors: dict[str, float]
    """Further named sensor values of the backend (the MBoard's raw and scaled channels)."""


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    reason: str | None = None
    """Why it is degraded (left out when ok): the loop stopped, the robot does not answer,
    recordings stopped (e.g. "recordings stopped: disk full")."""
    backend: str
    connected: bool
    """The robot answers: on the MBoard the cable, kept current while paused too."""
    link: dict[str, Any] | None = None
    """The backend's link health (MBoard: device, streaming, counters, last error); left
    out for a backend without one."""


class Trajectory(BaseModel):
    """``GET /api/trajectory``: the body's path since the last reset, for a plot of the whole walk."""

    points: list[list[float]]
    """[x, y] world positions, m, oldest first (empty when the backend has no pose); thinned
    evenly, so the whole walk fits a bounded number of points."""
    every_updates: int
    """Controller updates between two points (doubles whenever the path fills up)."""
    step: int
    """The update of the last point's state (as in ``State.step``)."""


class SimConfig(BaseModel):
    """The simulated robot: which physics engine integrates the one physical model, and how."""

    engine: str
    physics_dt_s: float
    solver_iterations: int


class Config(BaseModel):
    """``GET /api/config``: what the dashboard needs to embed the 3D view and talk to us."""

    backend: str
    viser_port: int | None
    """None when the 3D view is off."""
    target_hz: float
    """Controller updates per second of robot time."""
    speed: float | None
    """Wall-clock speed factor; None = as fast as possible."""
    telemetry_hz: float
    token_required: bool
    version: str
    sim: SimConfig | None
    """The simulator's engine and numerics; None on the real robot."""
    legs: list[str] = list(LEGS)
    motor_names: list[str] = list(MOTOR_NAMES)


class Ack(BaseModel):
    """Reply to a mutation: what the change did, plus the state it left."""

    ok: Literal[True] = True
    detail: str


# --- telemetry -------------------------------------------------------------------------


class FrameCpg(BaseModel):
    id: int
    period: int | None
    synchronized: bool
    effective_period: int | None
    output: list[float]
    mu: float
    converged: bool


class UpdateFields(BaseModel):
    """What one controller update shows, live (:class:`Frame`) and recorded
    (:class:`ReplayFrame`), under the same names."""

    t: float
    """Robot time since the last reset, s (docs/api.md, "Control server API")."""
    step: int
    """Controller updates since the last reset."""
    running: bool
    estop: bool
    connected: bool
    network: int
    """Number of CPGs (1, 3 or 6)."""
    motors: list[float] = Field(min_length=19, max_length=19)
    """The 19 commands of the update, AMOSII order (controller.layout.MOTOR_NAMES)."""
    joints: list[float] | None
    """18 leg joint angles, rad (URDF joint frame)."""
    joints_measured: bool
    """False when ``joints`` are the commanded angles because the robot reports none."""
    contacts: list[bool] | None
    swing: list[bool] = Field(min_length=6, max_length=6)
    """Leg lifted by the update's commands (LEGS order)."""
    legs: dict[str, DamageMode | None]
    """Damage per leg."""
    pose: Pose | None


class Frame(UpdateFields):
    """One telemetry frame on ``/ws`` (``type = "frame"``): the latest controller update,
    sent at the telemetry rate (``--telemetry-hz``, 30 by default; the same ``step`` again
    when no update came in between; stale frames dropped per client)."""

    type: Literal["frame"] = "frame"
    link_lost: bool = False
    """The link to the robot was lost while it walked, so the session paused itself (and
    stays paused when the link is back: start again); cleared by start."""
    cpgs: list[FrameCpg]
    odometry: OdometryState | None
    drive: Direction
    foot_sensors: list[float] | None
    """As in ``State``."""
    sensors: dict[str, float]
    """As in ``State``."""
    loop: LoopStats
    """The loop's self-measurement as of this update."""


# --- WebSocket commands ----------------------------------------------------------------


class WsCommandBase(Strict):
    ref: str | SInt | None = Field(default=None, description="Echoed in the ack/error.")


class WsSetCpg(WsCommandBase, CpgPatch):
    cmd: Literal["set_cpg"]
    id: SInt


class WsSetNetwork(WsCommandBase, NetworkPut):
    cmd: Literal["set_network"]


class WsSetGait(WsCommandBase, GaitPost):
    cmd: Literal["set_gait"]


class WsSetDamage(WsCommandBase):
    cmd: Literal["set_damage"]
    leg: str
    mode: DamageMode | None
    """None repairs."""


class WsSetDrive(WsCommandBase, DrivePut):
    cmd: Literal["set_drive"]


class WsSetSpeed(WsCommandBase, SpeedPut):
    cmd: Literal["set_speed"]


class WsSimple(WsCommandBase):
    cmd: Literal["start", "pause", "reset", "estop", "clear_estop"]


WsCommand = Annotated[
    WsSetCpg | WsSetNetwork | WsSetGait | WsSetDamage | WsSetDrive | WsSetSpeed | WsSimple,
    Field(discriminator="cmd"),
]


class WsAck(BaseModel):
    type: Literal["ack"] = "ack"
    cmd: str
    ref: str | int | None = None
    detail: str


class WsError(BaseModel):
    type: Literal["error"] = "error"
    cmd: str | None = None
    ref: str | int | None = None
    status: int
    """The HTTP status the same request would get over REST (401, 404, 409, 422)."""
    detail: Any


# --- experiments and recordings --------------------------------------------------------


class JobStatus(str, enum.Enum):
    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    INTERRUPTED = "interrupted"
    """The server stopped while the job ran."""
    CANCELLED = "cancelled"
    """Cancelled by a user (``DELETE /api/experiments/{id}`` or ``/api/compensate/{id}``); its processes were stopped."""


class ExperimentInfo(BaseModel):
    id: str
    name: str
    trials: int
    seed: int
    settings: dict[str, Any]
    status: JobStatus
    progress: float = Field(ge=0, le=1)
    created: float
    """Unix time, s."""
    finished: float | None
    error: str | None
    result: dict[str, Any] | None
    """run_experiment(...).to_dict() without figure paths: trials, summary, table_md."""
    figures: list[str]
    """URLs under /api/experiments/{id}/figures/."""
    trials_csv: str | None = None
    """URL of every trial as CSV, once done."""


class ExperimentCreated(BaseModel):
    id: str
    url: str


class RecordingInfo(BaseModel):
    id: str
    name: str | None
    active: bool
    created: float
    """Unix time, s."""
    rows: int
    """Rows committed to disk."""
    dropped: int = 0
    """Updates not recorded because the writer was behind (server.storage.Recorder)."""
    stopped_reason: str | None = None
    """Why it stopped by itself ("stopped: disk full", "the server stopped while it
    recorded"); None while active, when stopped on request or after its max duration."""
    csv_url: str


# --- compensation jobs (docs/compensation.md) ----------------------------------------


class CompensationMethod(str, enum.Enum):
    AUTO = "auto"
    """Exhaustive for 3 CPGs, TPE for 6."""
    EXHAUSTIVE = "exhaustive"
    SA = "sa"
    TPE = "tpe"


LegName = Literal[LEGS]


class CompensateCreate(Strict):
    """``POST /api/compensate``: search CPG settings for a damage (server.compensation)."""

    damage: Annotated[dict[LegName, DamageMode], Field(min_length=1)] | None = None
    """None = the live robot's current damage."""
    cpgs: Annotated[Literal[3, 6], JsonNumber] = 3
    method: CompensationMethod = CompensationMethod.AUTO
    budget: Annotated[int, Field(ge=2, le=2000), JsonNumber] | None = None
    """Trials for sa/tpe (None = their default); the exhaustive search measures the whole space."""
    seed: SInt = Field(default=0, ge=0, le=2**31 - 1)
    base_period: Annotated[Literal[4, 5, 6, 8, 9], JsonNumber] | None = None
    """The uncompensated gait period; None = the live master's."""
    settings: JobSettings = Field(default_factory=dict)
    """TrialSettings fields of every trial (distance_m, settle_s, warmup_updates, ...), but not
    the ones the search sets (n_cpgs, periods, synchronized, damage)."""
    apply: SBool = False
    """Apply the best setting to the live robot when the job finishes."""


class CompensationBest(BaseModel):
    label: str
    """e.g. ``8/5/s``: master 8, middle at 5, hind synchronized."""
    periods: list[int]
    synchronized: list[bool]
    """Per CPG; the master's is always false."""
    cost: float | None
    """Walk cost (m at 2 m; lower is better); None before any full-length walk."""


class CompensationInfo(BaseModel):
    """``GET /api/compensate/{id}``."""

    id: str
    status: JobStatus
    """Cancelled: stopped on request; ``result`` holds the best found until then when the search got that far."""
    progress: float = Field(ge=0, le=1)
    trials_done: int
    trials_total: int
    best: CompensationBest | None
    """Best so far at full length."""
    request: dict[str, Any]
    """What the search was asked: damage, cpgs, method, budget, seed, base_period, settings, apply."""
    created: float
    """Unix time, s."""
    finished: float | None
    error: str | None
    result: dict[str, Any] | None
    """CompensationResult.to_dict(): best, ranking, before/after walks with their paths, ..."""
    applied: str | None
    """What applying the best setting live did, once it was applied."""


class CompensationCreated(BaseModel):
    id: str
    url: str


# --- the 3D view ----------------------------------------------------------------------


class View3d(Strict):
    """``GET/PUT /api/view3d``: settings of the viser 3D view, shared by every viewer."""

    follow: bool = Field(strict=True)
    """The camera follows the robot's body; off, each viewer orbits freely."""


class View3dReplay(Strict):
    """``PUT /api/view3d/replay``: show a recorded update in the 3D view (a ghost robot)."""

    recording: str
    row: int = Field(ge=0, strict=True)


class View3dState(BaseModel):
    """``GET /api/view3d``: the 3D view's settings and the replayed update it shows, if any."""

    follow: bool
    replay: View3dReplay | None


# --- replay of recordings -------------------------------------------------------------


class ReplayCpg(BaseModel):
    id: int
    period: int | None
    synchronized: bool | None
    effective_period: int | None
    """The period it runs at: the master's while synchronized."""
    output: list[float] = Field(min_length=2, max_length=2)


class ReplayFrame(UpdateFields):
    """One recorded controller update in the shape of a telemetry frame (``Frame``), with
    what a recording keeps (no loop statistics, drive, sensors, μ or convergence)."""

    row: int
    """Index of the row in the recording, from 0."""
    cpgs: list[ReplayCpg]
    odometry: dict[str, float | None] | None
    """distance_m, lateral_deviation_m, heading_change_deg."""


class ReplayPage(BaseModel):
    """``GET /api/recordings/{id}/frames``: a bounded page of a recording."""

    recording: RecordingInfo
    start: int
    frames: list[ReplayFrame]


class ReplayPath(BaseModel):
    """``GET /api/recordings/{id}/path``: the body's path over the whole recording, thinned."""

    points: list[tuple[int, float, float]]
    """[row, x, y] (world, m), at most ``max_points`` rows evenly spaced, the last row included."""
    resets: list[int]
    """Rows where the robot was reset (its step counter went back): a path starts again there."""
