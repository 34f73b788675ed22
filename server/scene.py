"""The viser 3D view of the live robot (docs/api.md, "3D view").

The AMOSII URDF (urdf/amosii.urdf, amosii.md §7) is animated from the measured joint
angles (or the commanded ones when the backend measures none) and the body pose. Damaged
legs are coloured, a marker on each foot is filled while the foot is on the ground; the
trajectory trace and the straight reference line (along the heading at reset, amosii.md §9)
lie on the floor. Every node is created once; each frame is one atomic batch of property
updates, written by this module's own thread from the session's latest update, so the loop
thread never waits for the 3D view.

While a page replays a recording, a translucent amber ghost shows the replayed update (PUT
/api/view3d/replay) and the camera follows it.

The view is embedded in the dashboard, so it shows the robot and none of viser's chrome:
no logo, the control panel minimized (the camera switch is the dashboard's, PUT
/api/view3d), viser's own "software rendering" notice withdrawn (the dashboard words it).
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import numpy as np
import viser
import viser.transforms as tf
import yourdfpy
from viser._messages import RemoveNotificationMessage
from viser.extras import ViserUrdf

from controller.layout import LEG_JOINT_NAMES, LEGS, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage
from server.session import RobotSession, Snapshot

log = logging.getLogger(__name__)

URDF_PATH = Path(__file__).resolve().parent.parent / "urdf" / "amosii.urdf"

HEALTHY_RGB = (0.62, 0.64, 0.68)
DAMAGE_RGB = {
    LegDamage.CTR_LOCKED: (0.95, 0.55, 0.1),
    LegDamage.LIFTED: (0.85, 0.2, 0.8),
    LegDamage.UNPOWERED: (0.9, 0.15, 0.15),
}
TRACE_RGB = (0.1, 0.45, 0.95)


def rgb255(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
    """A mesh's ``color`` is assigned as 0..255 ints (viser casts only at creation)."""
    return tuple(int(round(c * 255)) for c in rgb)


REFERENCE_RGB = (0.2, 0.7, 0.3)
#: Foot contact markers: filled on the ground, a wire outline in the air (the dashboard's
#: top view draws feet the same way).
CONTACT_RGB = (0.09, 0.64, 0.29)
CONTACT_RADIUS_M = 0.022
#: The replayed robot: translucent amber, the dashboard's replay colour.
REPLAY_RGBA = (0.96, 0.62, 0.04, 0.5)
#: A replay ghost not posed for this long is hidden (its page closed without a word), s.
REPLAY_TIMEOUT_S = 15.0
#: Trace length in points; the trace keeps the most recent ones.
TRACE_POINTS = 2000
#: Minimum distance between two trace points, m (a path, not a pile of samples).
TRACE_SPACING_M = 0.01
REFERENCE_LENGTH_M = 3.0
#: The camera looks at the body from behind, left and above (a unit direction) ...
CAMERA_DIRECTION = np.array([-0.9, 0.6, 0.6]) / np.linalg.norm([-0.9, 0.6, 0.6])
#: ... through a lens of this vertical field of view ...
CAMERA_FOV_RAD = np.deg2rad(50.0)
#: ... from the distance at which the standing robot fills this fraction of the view height.
ROBOT_VIEW_FRACTION = 1.0 / 3.0
FLOOR_Z_M = 0.002
#: viser's notification id for its software-WebGL warning (viser client BrowserWarning.tsx).
VISER_SOFTWARE_GL_NOTICE = "webgl-software-rendering"


def view_fraction(corners: np.ndarray, distance: float, direction: np.ndarray = CAMERA_DIRECTION,
                  fov: float = CAMERA_FOV_RAD) -> float:
    """Fraction of the view height the points (relative to the look-at point) fill for a
    perspective camera at ``distance`` along ``direction``, z up."""
    forward = -direction
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = corners - distance * direction
    y = (rel @ up) / ((rel @ forward) * np.tan(fov / 2))
    return float((y.max() - y.min()) / 2)


def standing_corners(urdf: yourdfpy.URDF) -> np.ndarray:
    """The eight corners of the standing robot's bounding box, about its body origin (this
    poses ``urdf``)."""
    standing = commands_to_joint_angles(standing_commands())
    urdf.update_cfg({name: standing[LEG_JOINT_NAMES.index(name)] if name in LEG_JOINT_NAMES else 0.0
                     for name in urdf.actuated_joint_names})
    low, high = urdf.scene.bounds
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])


def framing_distance(corners: np.ndarray, fraction: float = ROBOT_VIEW_FRACTION) -> float:
    """Camera distance at which ``corners`` fill ``fraction`` of the view height (bisection:
    the fraction falls as the distance grows)."""
    near, far = 0.05, 20.0
    for _ in range(60):
        mid = (near + far) / 2
        near, far = (mid, far) if view_fraction(corners, mid) > fraction else (near, mid)
    return (near + far) / 2


class Trace:
    """A fixed-size polyline buffer drawn as line segments (no nodes created per frame)."""

    def __init__(self, capacity: int = TRACE_POINTS):
        self.points = np.zeros((capacity, 3), dtype=np.float32)
        self.count = 0

    def clear(self) -> None:
        self.count = 0

    def add(self, xy: np.ndarray) -> bool:
        """Append a floor point if it is far enough from the last; True when it changed."""
        p = np.array([xy[0], xy[1], FLOOR_Z_M], dtype=np.float32)
        if self.count and np.linalg.norm(p - self.points[self.count - 1]) < TRACE_SPACING_M:
            return False
        if self.count == len(self.points):
            self.points[:-1] = self.points[1:]
            self.count -= 1
        self.points[self.count] = p
        self.count += 1
        return True

    def segments(self) -> np.ndarray:
        """(capacity - 1, 2, 3) segments; the unused tail collapses onto the last point."""
        pts = self.points.copy()
        if self.count:
            pts[self.count:] = pts[self.count - 1]
        return np.stack([pts[:-1], pts[1:]], axis=1)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (N, 4) wxyz quaternions."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.column_stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def _leg_of(mesh_name: str) -> str | None:
    parts = mesh_name.split("/")
    for leg in LEGS:
        if any(part.endswith(f"_{leg}") for part in parts):
            return leg
    return None


class PosedRobot:
    """One AMOSII model in the scene: a root frame at the body pose, the URDF's meshes, and
    its revolute joints posed by a few numpy operations per frame.

    ViserUrdf.update_cfg recomputes every joint (fixed ones too) through the full kinematics
    and a matrix-to-quaternion per joint, which costs tens of ms per frame on a busy machine
    and holds the GIL against the control loop. A revolute joint's frame only turns about its
    axis: its position is constant and its orientation is origin * rotation(axis, q).
    """

    def __init__(self, server: viser.ViserServer, urdf: yourdfpy.URDF, root: str,
                 rgb: tuple[float, ...]):
        self.root = server.scene.add_frame(root, show_axes=False)
        self.urdf = ViserUrdf(server, urdf, root_node_name=root, mesh_color_override=rgb)
        self.urdf.update_cfg(np.zeros(len(urdf.actuated_joint_names)))  # fixed joints, once
        frames, origins, axes, index = [], [], [], []
        # ViserUrdf keeps one frame per joint, in joint_map order (viser 1.1).
        for joint, frame in zip(urdf.joint_map.values(), self.urdf._joint_frames):
            if joint.type not in ("revolute", "continuous"):
                continue
            origin = np.eye(4) if joint.origin is None else joint.origin
            frames.append(frame)
            origins.append(tf.SO3.from_matrix(origin[:3, :3]).wxyz)
            axes.append(np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis))
            # Angle source: the 18 leg joints (LEG_JOINT_NAMES order), then BJ.
            index.append(LEG_JOINT_NAMES.index(joint.name) if joint.name in LEG_JOINT_NAMES else 18)
        self._frames = frames
        self._origin_wxyz = np.array(origins)
        self._axes = np.array(axes)
        self._index = np.array(index)

    def pose(self, angles: np.ndarray, body: np.ndarray | None) -> None:
        """19 joint angles (LEG_JOINT_NAMES, then BJ) and the body pose (x, y, z, roll, pitch, yaw)."""
        half = angles[self._index] / 2.0
        rotation = np.column_stack([np.cos(half), np.sin(half)[:, None] * self._axes])
        for frame, wxyz in zip(self._frames, _quat_mul(self._origin_wxyz, rotation)):
            frame.wxyz = wxyz
        if body is not None:
            self.root.position = body[:3]
            self.root.wxyz = tf.SO3.from_rpy_radians(*body[3:]).wxyz


class RobotScene:
    """Owns the viser server and keeps its scene in step with the session."""

    def __init__(self, session: RobotSession, host: str, port: int, rate_hz: float):
        self.session = session
        self.period_s = 1.0 / rate_hz
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        self.follow = True
        """The camera follows the body (PUT /api/view3d); off, the user orbits freely."""
        self._stop = threading.Event()
        gui = self.server.gui
        gui.configure_theme(show_logo=False, show_share_button=False, control_width="small")
        # viser cannot hide its control panel: minimized to its connection chip, bottom left.
        gui.main_panel.minimize()
        gui.main_panel.float(x=8, y=-8, width=150)
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=6.0, height=6.0, cell_size=0.1, position=(1.5, 0.0, 0.0))
        self._urdf_model = urdf = yourdfpy.URDF.load(URDF_PATH)
        self.robot = PosedRobot(self.server, urdf, "/amosii", HEALTHY_RGB)
        self.urdf = self.robot.urdf
        self.camera_offset = framing_distance(standing_corners(urdf)) * CAMERA_DIRECTION
        self.server.initial_camera.fov = CAMERA_FOV_RAD
        self.server.initial_camera.position = self.camera_offset
        self.server.initial_camera.look_at = (0.0, 0.0, 0.0)
        self._contacts = self._add_contact_markers()
        self._replay: PosedRobot | None = None
        self._replay_lock = threading.Lock()
        self._replay_seen = 0.0
        """time.monotonic() of the last replayed pose; the ghost goes after REPLAY_TIMEOUT_S."""
        self.replay_source: object = None
        self._contact_shown: list[bool | None] = [None] * len(LEGS)
        self._leg_meshes = {leg: [m for m in self.urdf._meshes if _leg_of(m.name) == leg] for leg in LEGS}
        self._colours = {leg: None for leg in LEGS}
        self.trace = Trace()
        self._trace_handle = scene.add_line_segments("/trace", self.trace.segments(), TRACE_RGB, thickness=0.008)
        self._reference = scene.add_line_segments("/reference", self._reference_segment(None), REFERENCE_RGB,
                                                  thickness=0.006)
        self._reference_from = None
        self._stale = False
        """Updates went by without a viewer: the next render writes everything."""
        self.server.on_client_connect(self._on_connect)
        self._thread = threading.Thread(target=self._run, name="viser-scene", daemon=True)
        self._thread.start()

    def _add_contact_markers(self) -> list:
        """One sphere per foot, a child of the foot's frame (LEGS order)."""
        feet = {frame.name.rsplit("/", 1)[-1]: frame.name for frame in self.urdf._joint_frames}
        return [self.server.scene.add_icosphere(f"{feet[f'foot_{leg}']}/contact", radius=CONTACT_RADIUS_M,
                                                color=rgb255(CONTACT_RGB), wireframe=True, cast_shadow=False)
                for leg in LEGS]

    def _on_connect(self, client: viser.ClientHandle) -> None:
        # viser shows its software-WebGL notice on every load and it cannot be closed from
        # the embedding page; the dashboard says it once in its own words (web/js/main.js).
        client._websock_connection.queue_message(RemoveNotificationMessage(VISER_SOFTWARE_GL_NOTICE))

    def show_replay(self, angles: np.ndarray, body: np.ndarray | None, source: object = None) -> None:
        """Pose the replay ghost (created at its first use): a recorded update beside the live
        robot, followed by the camera while it is shown. ``source`` says which (the API's)."""
        with self._replay_lock:
            self.replay_source = source
            if self._replay is None:
                self._replay = PosedRobot(self.server, self._urdf_model, "/replay", REPLAY_RGBA)
            with self.server.atomic():
                self._replay.pose(angles, body)
                self._replay.root.visible = True
            self._replay_seen = time.monotonic()

    def hide_replay(self) -> None:
        with self._replay_lock:
            if self._replay is not None:
                self._replay.root.visible = False
            self._replay_seen = 0.0
            self.replay_source = None

    @property
    def replaying(self) -> bool:
        return self._replay_seen > 0.0

    @staticmethod
    def _reference_segment(reset_pose: np.ndarray | None) -> np.ndarray:
        """The straight line the odometry measures against: from the reset position along
        the heading at reset."""
        x, y, yaw = (0.0, 0.0, 0.0) if reset_pose is None else (reset_pose[0], reset_pose[1], reset_pose[5])
        end = (x + REFERENCE_LENGTH_M * np.cos(yaw), y + REFERENCE_LENGTH_M * np.sin(yaw))
        return np.array([[[x, y, FLOOR_Z_M], [end[0], end[1], FLOOR_Z_M]]], dtype=np.float32)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.server.stop()

    def _run(self) -> None:
        last: Snapshot | None = None
        while not self._stop.wait(self.period_s):
            if self.replaying and time.monotonic() - self._replay_seen > REPLAY_TIMEOUT_S:
                self.hide_replay()  # the replaying page went away without saying so
            snapshot = self.session.latest
            if snapshot is last:
                continue
            last = snapshot
            try:
                if self.server.get_clients():
                    self.render(snapshot, full=self._stale)
                    self._stale = False
                else:
                    # Nobody watches: keep the path, write nothing (about 1 ms of the GIL per
                    # update saved); the next viewer gets everything at once.
                    self._track(snapshot)
                    self._stale = True
            except Exception:  # noqa: BLE001 - the 3D view must not take the server down
                log.exception("scene update failed")

    def _track(self, s: Snapshot) -> tuple[bool, bool]:
        """The path's bookkeeping for one update, no scene writes: (trace changed, reset)."""
        if s.pose is None:
            return False, False
        reset = s.reset_pose is not self._reference_from
        if reset:
            # A reset: start a new path and move the reference line to the new start.
            self._reference_from = s.reset_pose
            self.trace.clear()
        return self.trace.add(s.pose[:2]) or reset, reset

    def render(self, s: Snapshot, full: bool = False) -> None:
        """One atomic update of the scene from one session update: what changed since the
        last render, or everything (``full``: after updates nobody watched)."""
        angles = np.append(s.joints, commands_to_joint_angles(s.motors)[18])
        trace_changed, reset = self._track(s)
        with self.server.atomic():
            self.robot.pose(angles, s.pose)
            for leg in LEGS:
                mode = s.damage[leg]
                if full or mode != self._colours[leg]:
                    self._colours[leg] = mode
                    for mesh in self._leg_meshes[leg]:
                        mesh.color = rgb255(HEALTHY_RGB if mode is None else DAMAGE_RGB[mode])
            if s.contacts is not None:
                for marker, shown, on_ground in zip(self._contacts, self._contact_shown, s.contacts):
                    if full or bool(on_ground) is not shown:
                        marker.wireframe = not on_ground
                self._contact_shown = [bool(c) for c in s.contacts]
            if s.pose is None:
                return
            if reset or full:
                self._reference.points = self._reference_segment(s.reset_pose)
            if trace_changed or full:
                self._trace_handle.points = self.trace.segments()
            if self.follow:
                position = s.pose[:3]
                with self._replay_lock:
                    if self.replaying:
                        position = self._replay.root.position
                for client in self.server.get_clients().values():
                    # A tab closed since get_clients(): the write is never delivered, and
                    # that is all it is (no warning for it).
                    with client._websock_connection.get_message_buffer().sanctioned_dead_writes():
                        client.camera.look_at = position
                        client.camera.position = position + self.camera_offset
