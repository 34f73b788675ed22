"""The viser 3D view of the live robot (issue 4).

The AMOSII URDF (urdf/amosii.urdf, amosii.md §7) is animated from the measured joint
angles (or the commanded ones when the backend measures none) and the body pose. Damaged
legs are coloured; the trajectory trace and the straight reference line (along the heading
at reset, amosii.md §9) lie on the floor. Every node is created once; each frame is one
atomic batch of property updates, written by this module's own thread from the session's
latest update, so the loop thread never waits for the 3D view.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import numpy as np
import viser
import viser.transforms as tf
import yourdfpy
from viser.extras import ViserUrdf

from controller.layout import LEG_JOINT_NAMES, LEGS, commands_to_joint_angles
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
#: Trace length in points; the trace keeps the most recent ones.
TRACE_POINTS = 2000
#: Minimum distance between two trace points, m (a path, not a pile of samples).
TRACE_SPACING_M = 0.01
REFERENCE_LENGTH_M = 3.0
#: Camera offset from the body while following, m (behind, left, above).
CAMERA_OFFSET_M = np.array([-0.9, 0.6, 0.6])
FLOOR_Z_M = 0.002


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


class RobotScene:
    """Owns the viser server and keeps its scene in step with the session."""

    def __init__(self, session: RobotSession, host: str, port: int, rate_hz: float):
        self.session = session
        self.period_s = 1.0 / rate_hz
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        self.follow = True
        self._stop = threading.Event()
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=6.0, height=6.0, cell_size=0.1, position=(1.5, 0.0, 0.0))
        self.root = scene.add_frame("/amosii", show_axes=False)
        urdf = yourdfpy.URDF.load(URDF_PATH)
        self.urdf = ViserUrdf(self.server, urdf, root_node_name="/amosii", mesh_color_override=HEALTHY_RGB)
        self._init_joint_poses(urdf)
        self._leg_meshes = {leg: [m for m in self.urdf._meshes if _leg_of(m.name) == leg] for leg in LEGS}
        self._colours = {leg: None for leg in LEGS}
        self.trace = Trace()
        self._trace_handle = scene.add_line_segments("/trace", self.trace.segments(), TRACE_RGB, thickness=0.008)
        self._reference = scene.add_line_segments("/reference", self._reference_segment(None), REFERENCE_RGB,
                                                  thickness=0.006)
        self._reference_from = None
        follow = self.server.gui.add_checkbox("Camera follows", initial_value=True)
        follow.on_update(lambda _: setattr(self, "follow", follow.value))
        self._thread = threading.Thread(target=self._run, name="viser-scene", daemon=True)
        self._thread.start()

    def _init_joint_poses(self, urdf: yourdfpy.URDF) -> None:
        """Precompute the revolute joints' frames for :meth:`_pose_joints`.

        ViserUrdf.update_cfg recomputes every joint (fixed ones too) through the full
        kinematics and a matrix-to-quaternion per joint, which costs tens of ms per frame
        on a busy machine and holds the GIL against the control loop. A revolute joint's
        frame only turns about its axis: its position is constant and its orientation is
        origin * rotation(axis, q), a few numpy operations for all joints at once.
        """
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
        self._joint_frames = frames
        self._joint_origin_wxyz = np.array(origins)
        self._joint_axes = np.array(axes)
        self._joint_index = np.array(index)

    def _pose_joints(self, angles: np.ndarray) -> None:
        half = angles[self._joint_index] / 2.0
        rotation = np.column_stack([np.cos(half), np.sin(half)[:, None] * self._joint_axes])
        for frame, wxyz in zip(self._joint_frames, _quat_mul(self._joint_origin_wxyz, rotation)):
            frame.wxyz = wxyz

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
            snapshot = self.session.latest
            if snapshot is last:
                continue
            last = snapshot
            try:
                self.render(snapshot)
            except Exception:  # noqa: BLE001 - the 3D view must not take the server down
                log.exception("scene update failed")

    def render(self, s: Snapshot) -> None:
        """One atomic update of the scene from one session update."""
        angles = np.append(s.joints, commands_to_joint_angles(s.motors)[18])
        with self.server.atomic():
            self._pose_joints(angles)
            for leg in LEGS:
                mode = s.damage[leg]
                if mode != self._colours[leg]:
                    self._colours[leg] = mode
                    for mesh in self._leg_meshes[leg]:
                        mesh.color = rgb255(HEALTHY_RGB if mode is None else DAMAGE_RGB[mode])
            if s.pose is None:
                return
            position = s.pose[:3]
            self.root.position = position
            self.root.wxyz = tf.SO3.from_rpy_radians(*s.pose[3:]).wxyz
            if s.reset_pose is not self._reference_from:
                # A reset: start a new path and move the reference line to the new start.
                self._reference_from = s.reset_pose
                self._reference.points = self._reference_segment(s.reset_pose)
                self.trace.clear()
            if self.trace.add(position[:2]):
                self._trace_handle.points = self.trace.segments()
            if self.follow:
                for client in self.server.get_clients().values():
                    client.camera.look_at = position
                    client.camera.position = position + CAMERA_OFFSET_M
