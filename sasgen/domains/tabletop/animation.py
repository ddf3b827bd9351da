"""Replay animation: the scene in PyBullet (DIRECT, ``ER_TINY_RENDERER``) written as a GIF.

The robot is the packaged MICO URDF set to each recorded joint configuration (trajectory key
``robot_q`` or ``q``, shape ``(T, 6)``); tables are boxes, goals cubes, the human hand a sphere.
Without recorded joint configurations the arm stays at its start configuration and an
end-effector marker follows ``robot_ee`` instead.

The camera keeps the domain's viewing direction (``view``) and is moved back
until the whole arm, over every rendered frame (the links' bounding boxes), the goals, the
end-effector path and the human hand project inside the image, clear of the text lines at the
top and bottom (:func:`fit_camera`). Each goal cube carries its label (``G1 (user goal)``, ...)
drawn at its projected position.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from sasgen.domains.tabletop.layout import (
    BASE_POSITION,
    GOAL_HALF,
    HUMAN_RADIUS,
    MAIN_TABLE,
    SIDE_TABLE,
    WAYPOINT_RADIUS,
    WORKSPACE_PLATES,
)

__all__ = [
    "Camera",
    "SceneRenderer",
    "fit_camera",
    "frame_ticks",
    "joint_trajectory",
    "project_points",
    "render_gif",
    "scene_points",
]

#: Pixels kept free for the text lines at the top (time, states) and bottom (caption).
TEXT_BAND = 18
#: Pixels kept free at the left and right edges.
SIDE_MARGIN = 6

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

    #: Near and far clipping planes of the projection.
    near: float = 0.05
    far: float = 10.0

    def matrices(self, *, width: int, height: int) -> tuple[list[float], list[float]]:
        """PyBullet's ``(view, projection)`` matrices (column-major 4 x 4 as 16 floats)."""
        import pybullet as p

        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=list(self.target), distance=self.distance, yaw=self.yaw,
            pitch=self.pitch, roll=0.0, upAxisIndex=2)
        proj = p.computeProjectionMatrixFOV(fov=self.fov, aspect=width / height,
                                            nearVal=self.near, farVal=self.far)
        return list(view), list(proj)


def project_points(camera: Camera, points: np.ndarray, *, width: int,
                   height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of world points in a ``width`` x ``height`` image of ``camera``.

    Args:
        camera: The camera.
        points: ``(N, 3)`` world points.
        width: Image width.
        height: Image height.

    Returns:
        ``(uv, in_front)``: ``(N, 2)`` pixel columns and rows (row 0 at the top) and whether each
        point lies in front of the camera.
    """
    view, proj = camera.matrices(width=width, height=height)
    m = np.asarray(proj, dtype=np.float64).reshape(4, 4).T @ \
        np.asarray(view, dtype=np.float64).reshape(4, 4).T
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    clip = np.column_stack([pts, np.ones(len(pts))]) @ m.T
    w = clip[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = clip[:, :2] / w[:, None]
    uv = np.column_stack([(ndc[:, 0] + 1.0) * 0.5 * width, (1.0 - ndc[:, 1]) * 0.5 * height])
    return uv, w > camera.near


def _inside(camera: Camera, points: np.ndarray, width: int, height: int) -> bool:
    uv, front = project_points(camera, points, width=width, height=height)
    return bool(front.all()
                and (uv[:, 0] >= SIDE_MARGIN).all() and (uv[:, 0] <= width - SIDE_MARGIN).all()
                and (uv[:, 1] >= TEXT_BAND).all() and (uv[:, 1] <= height - TEXT_BAND).all())


def fit_camera(camera: Camera, points: np.ndarray, *, width: int, height: int) -> Camera:
    """``camera``'s viewing direction aimed at the centre of ``points``, at the smallest
    distance (to 1 mm) at which every point projects inside the image, clear of the text bands.

    Args:
        camera: Gives yaw, pitch and field of view.
        points: ``(N, 3)`` world points that must be visible.
        width: Image width.
        height: Image height.

    Raises:
        ValueError: When ``points`` is empty or the image leaves no room for the scene.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if pts.size == 0:
        raise ValueError("fit_camera needs at least one point")
    if height <= 2 * TEXT_BAND + 4 or width <= 2 * SIDE_MARGIN + 4:
        raise ValueError(f"a {width} x {height} image leaves no room for the scene")
    center = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    cam = _fit_distance(dataclasses.replace(camera, target=tuple(float(v) for v in center)),
                        pts, width, height)
    # Perspective moves the projected box off centre: re-centre it in the image and refit.
    for _ in range(3):
        uv, _ = project_points(cam, pts, width=width, height=height)
        du = (uv[:, 0].min() + uv[:, 0].max()) / 2.0 - width / 2.0
        dv = (uv[:, 1].min() + uv[:, 1].max()) / 2.0 - height / 2.0
        view, _ = cam.matrices(width=width, height=height)
        rows = np.asarray(view, dtype=np.float64).reshape(4, 4).T
        metres = 2.0 * cam.distance * np.tan(np.radians(cam.fov) / 2.0) / height
        target = np.asarray(cam.target) + metres * (du * rows[0, :3] - dv * rows[1, :3])
        cam = _fit_distance(dataclasses.replace(cam, target=tuple(float(v) for v in target)),
                            pts, width, height)
    return cam


def _fit_distance(base: Camera, pts: np.ndarray, width: int, height: int) -> Camera:
    lo, hi = 0.1, 1.0
    while not _inside(dataclasses.replace(base, distance=hi), pts, width, height):
        lo, hi = hi, hi * 2.0
        if hi > 100.0:
            raise ValueError("no camera distance shows every point")
    while hi - lo > 1e-3:
        mid = (lo + hi) / 2.0
        if _inside(dataclasses.replace(base, distance=mid), pts, width, height):
            hi = mid
        else:
            lo = mid
    return dataclasses.replace(base, distance=hi)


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
        from sasgen.domains.robot.kinematics import ARM_JOINT_NAMES, Q0, urdf_path
        from sasgen.quiet import import_pybullet, open_direct_client

        self._p = import_pybullet()
        self.client = open_direct_client(self)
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

    def robot_corners(self) -> np.ndarray:
        """The 8 corners of the bounding box of every robot link (base included), ``(8 L, 3)``,
        in the current pose."""
        c = self.client
        out = []
        for link in range(-1, c.getNumJoints(self.robot)):
            lo, hi = (np.asarray(v, dtype=np.float64) for v in c.getAABB(self.robot, link))
            out.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                 for z in (lo[2], hi[2])]))
        return np.concatenate(out)

    def render(self, camera: Camera, *, width: int, height: int) -> np.ndarray:
        """An RGB image ``(height, width, 3)`` from TinyRenderer."""
        p = self._p
        view, proj = camera.matrices(width=width, height=height)
        _, _, rgba, _, _ = self.client.getCameraImage(
            width, height, viewMatrix=view, projectionMatrix=proj, renderer=p.ER_TINY_RENDERER,
            lightDirection=[0.6, 0.4, 2.0], shadow=1)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    def close(self) -> None:
        from sasgen.quiet import close_client

        close_client(self.client)


def scene_points(scene: SceneRenderer, trajectories: Mapping[str, np.ndarray],
                 ticks: Sequence[int]) -> np.ndarray:
    """What a replay frame must show: the arm's link boxes at every frame tick (the start pose
    without a joint record), the goal cubes, the EE path, the human hand and the waypoints.

    Leaves the arm in the pose of the last tick (callers set each frame's pose anyway).
    """
    q = joint_trajectory(trajectories)
    pts = []
    if q is None or not scene.show_arm_joints:
        pts.append(scene.robot_corners())
    else:
        for i in ticks:
            scene.set_q(q[i])
            pts.append(scene.robot_corners())
    goals = np.asarray(trajectories["goals"], dtype=np.float64).reshape(-1, 3)
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * GOAL_HALF
    pts += [g + cube for g in goals]
    pts.append(np.asarray(trajectories["robot_ee"], dtype=np.float64).reshape(-1, 3))
    human = trajectories.get("human")
    if human is not None:
        h = np.asarray(human, dtype=np.float64).reshape(-1, 3)
        pts += [h + HUMAN_RADIUS, h - HUMAN_RADIUS]
    waypoints = trajectories.get("waypoints")
    if waypoints is not None:
        pts.append(np.asarray(waypoints, dtype=np.float64).reshape(-1, 3))
    return np.concatenate([p for p in pts if len(p)])


def _draw_goal_labels(draw, camera: Camera, goals: np.ndarray, labels: Sequence[str], *,
                      width: int, height: int) -> None:
    if not len(labels):
        return
    tops = np.asarray(goals, dtype=np.float64).reshape(-1, 3) + np.array([0.0, 0.0, GOAL_HALF])
    uv, front = project_points(camera, tops, width=width, height=height)
    placed: list[tuple[int, int, int, int]] = []
    for i, (label, (u, v), ok) in enumerate(zip(labels, uv, front)):
        if not ok or not np.isfinite([u, v]).all():
            continue
        rgb = tuple(int(255 * c) for c in _GOAL_COLORS[i % len(_GOAL_COLORS)][:3])
        x0, y0, x1, y1 = draw.textbbox((0, 0), label)
        w, h = x1 - x0, y1 - y0
        # Above the cube, shifted left / right in turn; a label that would cover an earlier
        # one (goals close together) goes higher up.
        shift = w / 4 if i % 2 else -w / 4
        lx = int(np.clip(u - w / 2 + shift, 2, width - w - 3))
        ly = int(v - h - 12)
        while any(lx - 2 <= bx1 and bx0 <= lx + w + 2 and ly - 2 <= by1 and by0 <= ly + h + 2
                  for bx0, by0, bx1, by1 in placed) and ly > TEXT_BAND:
            ly -= h + 6
        ly = int(np.clip(ly, TEXT_BAND, height - TEXT_BAND - h - 2))
        placed.append((lx - 2, ly - 2, lx + w + 2, ly + h + 2))
        draw.line([(u, v), (lx + w / 2, ly + h + 2)], fill=rgb, width=1)
        draw.rectangle(placed[-1], fill=(255, 255, 255), outline=rgb)
        draw.text((lx - x0, ly - y0), label, fill=(0, 0, 0))


def render_gif(
    trajectories: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    *,
    view: Camera,
    frames: int = 60,
    fps: int = 10,
    width: int = 480,
    height: int = 360,
    trail: int = 40,
    title: str = "",
    camera: Camera | None = None,
    goal_labels: Sequence[str] | None = None,
    state_text: Callable[[Mapping[str, np.ndarray], int], str] | None = None,
) -> tuple[Path, bool]:
    """Renders the recorded episode to an animated GIF.

    Args:
        trajectories: ``record=True`` trajectories (``t``, ``robot_ee``, ``goals``; optional
            ``robot_q``/``q``, ``human``, ``waypoints``, state codes).
        path: GIF path.
        view: The domain's viewing direction; :func:`fit_camera` moves it back until the arm
            and the goals fit.
        frames: Frames sampled over the episode.
        fps: Playback rate.
        width: Image width.
        height: Image height.
        trail: EE trail markers.
        title: Caption drawn on every frame.
        camera: Use this camera as it is (default: ``view`` fitted by :func:`fit_camera`).
        goal_labels: One label per goal, drawn at the goal (default ``G1``, ``G2``, ...;
            ``[]``: none).
        state_text: ``state_text(trajectories, tick)``: the agents' states at a tick, drawn
            after the time (the domain's; none by default).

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
    ticks = frame_ticks(len(t), frames)
    goals = np.asarray(trajectories["goals"], dtype=np.float64).reshape(-1, 3)
    labels = [f"G{i + 1}" for i in range(len(goals))] if goal_labels is None else list(goal_labels)
    images = []
    try:
        if camera is None:
            camera = fit_camera(view, scene_points(scene, trajectories, ticks),
                                width=width, height=height)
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
            _draw_goal_labels(draw, camera, goals, labels, width=width, height=height)
            draw.text((6, 4), f"t = {t[i]:6.2f} s   {state_text(trajectories, i) if state_text else ''}",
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
