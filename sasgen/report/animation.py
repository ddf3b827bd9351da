"""Replay animation: the scene in PyBullet (DIRECT, ``ER_TINY_RENDERER``) written as a GIF.

The robot is the packaged MICO URDF set to each recorded joint configuration (trajectory key
``robot_q`` or ``q``, shape ``(T, 6)``); tables are boxes, goals cubes, the human hand a sphere.
Without recorded joint configurations the arm stays at its start configuration and an
end-effector marker follows ``robot_ee`` instead.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from sasgen.report.layout import (
    BASE_POSITION,
    GOAL_HALF,
    HUMAN_RADIUS,
    MAIN_TABLE,
    SIDE_TABLE,
    WAYPOINT_RADIUS,
    WORKSPACE_PLATES,
)

__all__ = ["Camera", "SceneRenderer", "frame_ticks", "joint_trajectory", "render_gif"]

#: Trajectory keys holding per-tick arm joint configurations, in order of preference.
JOINT_KEYS = ("robot_q", "q")

_GOAL_COLORS = ((0.89, 0.10, 0.11, 1.0), (0.22, 0.49, 0.72, 1.0), (0.30, 0.69, 0.29, 1.0),
                (0.60, 0.31, 0.64, 1.0))


@dataclasses.dataclass(frozen=True)
class Camera:
    """An orbit camera (``computeViewMatrixFromYawPitchRoll``, z up).

    Attributes:
        target: Look-at point.
        distance: Distance from the target.
        yaw: Degrees about z.
        pitch: Degrees (negative looks down).
        fov: Vertical field of view in degrees.
    """

    target: tuple[float, float, float]
    distance: float
    yaw: float
    pitch: float
    fov: float = 50.0

    @classmethod
    def for_kind(cls, kind: str) -> Camera:
        """A camera framing the teleop side table or the whole collaboration L."""
        if kind == "teleop":
            return cls(target=(0.52, 0.12, 0.9), distance=1.0, yaw=125.0, pitch=-45.0)
        return cls(target=(0.45, 0.3, 0.86), distance=1.7, yaw=125.0, pitch=-55.0)


def joint_trajectory(trajectories: Mapping[str, np.ndarray]) -> np.ndarray | None:
    """The per-tick joint configurations ``(T, 6)`` of a recording, or None if it has none."""
    for key in JOINT_KEYS:
        q = trajectories.get(key)
        if q is not None:
            q = np.asarray(q, dtype=np.float64)
            if q.ndim == 2 and q.shape[1] == 6 and len(q) == len(trajectories["t"]):
                return q
    return None


def frame_ticks(n_ticks: int, frames: int) -> np.ndarray:
    """``frames`` tick indices spread uniformly over ``n_ticks`` (always the first and last)."""
    if n_ticks <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.linspace(0, n_ticks - 1, max(min(frames, n_ticks), 1)).round().astype(int))


class SceneRenderer:
    """The replay scene in its own PyBullet DIRECT client.

    Args:
        goals: Goal centres ``(G, 3)``.
        human: Whether to show the human hand sphere.
        waypoints: Teleop user waypoints ``(K, 3)`` (small spheres), or None.
        show_arm_joints: False: the arm stays at its start pose and an EE marker moves.
        trail: Maximum EE trail markers.
    """

    def __init__(
        self,
        *,
        goals: np.ndarray,
        human: bool = False,
        waypoints: np.ndarray | None = None,
        show_arm_joints: bool = True,
        trail: int = 40,
    ) -> None:
        import pybullet
        from pybullet_utils import bullet_client

        from sasgen.domains.robot.kinematics import ARM_JOINT_NAMES, Q0, urdf_path

        self._p = pybullet
        self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        c = self.client
        for box, rgba in ((MAIN_TABLE, (0.80, 0.70, 0.55, 1.0)),
                          (SIDE_TABLE, (0.74, 0.63, 0.48, 1.0))):
            self._box(box.center, box.half, rgba)
        for plate in WORKSPACE_PLATES:
            self._box(plate.center, plate.half, (0.55, 0.70, 0.90, 1.0))
        for i, g in enumerate(np.asarray(goals, dtype=np.float64)):
            self._box(tuple(g), (GOAL_HALF,) * 3, _GOAL_COLORS[i % len(_GOAL_COLORS)])
        if waypoints is not None:
            for w in np.asarray(waypoints, dtype=np.float64):
                self._sphere(tuple(w), WAYPOINT_RADIUS, (0.95, 0.50, 0.10, 1.0))
        self.robot = c.loadURDF(urdf_path(), basePosition=BASE_POSITION,
                                baseOrientation=(0, 0, 0, 1), useFixedBase=True)
        names = {c.getJointInfo(self.robot, j)[1].decode(): j
                 for j in range(c.getNumJoints(self.robot))}
        self._arm = [names[n] for n in ARM_JOINT_NAMES]
        self.show_arm_joints = show_arm_joints
        self.set_q(Q0)
        self.human = self._sphere((0.91, 0.05, 0.96), HUMAN_RADIUS, (0.55, 0.25, 0.65, 0.9)) \
            if human else None
        self.ee_marker = None if show_arm_joints else \
            self._sphere(BASE_POSITION, 0.02, (0.1, 0.8, 0.2, 1.0))
        self._trail_max = int(trail)
        self._trail: list[int] = []

    # ------------------------------------------------------------------ bodies

    def _box(self, center, half, rgba) -> int:
        c = self.client
        vs = c.createVisualShape(self._p.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba))
        return c.createMultiBody(baseMass=0, baseVisualShapeIndex=vs, basePosition=list(center))

    def _sphere(self, center, radius, rgba) -> int:
        c = self.client
        vs = c.createVisualShape(self._p.GEOM_SPHERE, radius=radius, rgbaColor=list(rgba))
        return c.createMultiBody(baseMass=0, baseVisualShapeIndex=vs, basePosition=list(center))

    def _move(self, body: int, pos: Sequence[float]) -> None:
        self.client.resetBasePositionAndOrientation(body, list(pos), (0, 0, 0, 1))

    # ------------------------------------------------------------------ state

    def set_q(self, q: Sequence[float]) -> None:
        """Sets the six arm joints."""
        for j, v in zip(self._arm, q):
            self.client.resetJointState(self.robot, j, float(v))

    def set_state(self, *, q: Sequence[float] | None, ee: Sequence[float],
                  human: Sequence[float] | None) -> None:
        """Poses the scene for one tick (arm joints or EE marker, human hand)."""
        if q is not None and self.show_arm_joints:
            self.set_q(q)
        if self.ee_marker is not None:
            self._move(self.ee_marker, ee)
        if self.human is not None and human is not None:
            self._move(self.human, human)

    def add_trail(self, ee: Sequence[float]) -> None:
        """Drops an EE trail marker (the oldest is moved once the trail is full)."""
        if self._trail_max <= 0:
            return
        if len(self._trail) < self._trail_max:
            self._trail.append(self._sphere(ee, 0.008, (0.1, 0.6, 0.2, 1.0)))
        else:
            body = self._trail.pop(0)
            self._move(body, ee)
            self._trail.append(body)

    def render(self, camera: Camera, *, width: int, height: int) -> np.ndarray:
        """An RGB image ``(height, width, 3)`` from TinyRenderer."""
        p = self._p
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=list(camera.target), distance=camera.distance,
            yaw=camera.yaw, pitch=camera.pitch, roll=0.0, upAxisIndex=2)
        proj = p.computeProjectionMatrixFOV(fov=camera.fov, aspect=width / height,
                                            nearVal=0.05, farVal=10.0)
        _, _, rgba, _, _ = self.client.getCameraImage(
            width, height, viewMatrix=view, projectionMatrix=proj, renderer=p.ER_TINY_RENDERER,
            lightDirection=[0.6, 0.4, 2.0], shadow=1)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    def close(self) -> None:
        try:
            self.client.disconnect()
        except Exception:  # noqa: BLE001 - already gone
            pass


def _state_text(trajectories: Mapping[str, np.ndarray], i: int) -> str:
    parts = []
    for key, enum_name, module in (("robot_state", "RobotState", "robot"),
                                   ("human_state", "HumanState", "human")):
        codes = trajectories.get(key)
        if codes is None:
            continue
        code = int(np.asarray(codes)[i])
        try:
            import importlib

            enum = getattr(importlib.import_module(f"sasgen.domains.collab.{module}"), enum_name)
            name = enum(code).name.lower()
        except Exception:  # noqa: BLE001 - labels are cosmetic
            name = str(code)
        parts.append(f"{module}: {name}")
    return "   ".join(parts)


def render_gif(
    trajectories: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    *,
    kind: str,
    frames: int = 60,
    fps: int = 10,
    width: int = 480,
    height: int = 360,
    trail: int = 40,
    title: str = "",
    camera: Camera | None = None,
) -> tuple[Path, bool]:
    """Renders the recorded episode to an animated GIF.

    Args:
        trajectories: ``record=True`` trajectories (``t``, ``robot_ee``, ``goals``; optional
            ``robot_q``/``q``, ``human``, ``waypoints``, state codes).
        path: GIF path.
        kind: ``teleop`` or ``collab`` (camera framing).
        frames: Frames sampled over the episode.
        fps: Playback rate.
        width: Image width.
        height: Image height.
        trail: EE trail markers.
        title: Caption drawn on every frame.
        camera: Override the default camera.

    Returns:
        ``(path, used_joints)``: whether the arm followed recorded joint configurations.
    """
    from PIL import Image, ImageDraw

    t = np.asarray(trajectories["t"], dtype=np.float64)
    ee = np.asarray(trajectories["robot_ee"], dtype=np.float64)
    human = trajectories.get("human")
    q = joint_trajectory(trajectories)
    scene = SceneRenderer(goals=np.asarray(trajectories["goals"]), human=human is not None,
                          waypoints=trajectories.get("waypoints"),
                          show_arm_joints=q is not None, trail=trail)
    camera = camera or Camera.for_kind(kind)
    ticks = frame_ticks(len(t), frames)
    images = []
    try:
        last = 0
        for i in ticks:
            # Trail: every tick between frames, thinned to about `trail` markers per episode.
            stride = max(1, len(t) // max(trail, 1))
            for k in range(last, i + 1):
                if k % stride == 0:
                    scene.add_trail(ee[k])
            last = i + 1
            scene.set_state(q=None if q is None else q[i], ee=ee[i],
                            human=None if human is None else np.asarray(human)[i])
            img = Image.fromarray(scene.render(camera, width=width, height=height))
            draw = ImageDraw.Draw(img)
            draw.text((6, 4), f"t = {t[i]:6.2f} s   {_state_text(trajectories, i)}",
                      fill=(0, 0, 0))
            if title:
                draw.text((6, height - 14), title[:90], fill=(40, 40, 40))
            if q is None:
                draw.text((6, 16), "no joint record: EE marker only", fill=(160, 0, 0))
            images.append(img.convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
    finally:
        scene.close()
    path = Path(path)
    if not images:
        raise ValueError("empty trajectory: nothing to render")
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0, optimize=False)
    return path, q is not None
