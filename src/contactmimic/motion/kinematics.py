"""Robot kinematics for clips: what an importer needs of the robot (``Robot``), forward kinematics
per frame, and a full clip built from root and joint trajectories (body poses by FK, velocities by
finite differences), optionally resampled.

Every importer and the authoring IK end here, so a clip's body poses always agree with the robot
model. The robot model is passed in: any MjModel with a free root joint (``motion/`` knows no task).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import mujoco
import numpy as np

from contactmimic import quat
from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip


@dataclass
class ImportReport:
    source_format: str
    frames: int
    fps: float
    mapped_joints: int
    dropped_bodies: list[str] = field(default_factory=list)
    dropped_joints: list[str] = field(default_factory=list)
    derived: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Robot:
    """What an importer needs of the robot: its model, joint and body names, root joint."""

    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    body_names: tuple[str, ...]

    @classmethod
    def from_model(cls, model: mujoco.MjModel, joint_names=None) -> Robot:
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ConfigError("motion import: the robot model needs exactly one free root joint.")
        names = joint_names or [model.joint(j).name for j in range(model.njnt) if j != free[0]]
        root_body = int(model.jnt_bodyid[free[0]])
        bodies = [
            model.body(b).name for b in range(model.nbody) if b == root_body or _is_descendant(model, b, root_body)
        ]
        return cls(model=model, joint_names=tuple(names), body_names=tuple(bodies))


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


def _velocity(x: np.ndarray, fps: float) -> np.ndarray:
    return np.gradient(x, 1.0 / fps, axis=0)


def forward_kinematics(
    robot: Robot, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray, joint_names
) -> tuple[np.ndarray, np.ndarray]:
    """World poses (T, B, 3), (T, B, 4) of the robot's bodies for each frame."""
    model = robot.model
    data = mujoco.MjData(model)
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    root_adr = int(model.jnt_qposadr[free])
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in joint_names])
    bodies = np.array([model.body(n).id for n in robot.body_names])
    t = len(root_pos)
    pos, quat = np.zeros((t, len(bodies), 3)), np.zeros((t, len(bodies), 4))
    for i in range(t):
        data.qpos[:] = model.qpos0
        data.qpos[root_adr : root_adr + 3] = root_pos[i]
        data.qpos[root_adr + 3 : root_adr + 7] = root_quat[i]
        data.qpos[adr] = joint_pos[i]
        mujoco.mj_kinematics(model, data)
        pos[i], quat[i] = data.xpos[bodies], data.xquat[bodies]
    return pos, quat


def clip_from_joints(
    robot: Robot,
    *,
    fps: float,
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    joint_pos: np.ndarray,
    joint_names,
    source: str,
    license: str = "",
    objects: dict | None = None,
) -> MotionClip:
    """A full clip from root and joint trajectories: body poses by FK, velocities by differences."""
    body_pos, body_quat = forward_kinematics(robot, root_pos, root_quat, joint_pos, joint_names)
    objects = objects or {}
    return MotionClip(
        fps=fps,
        joint_names=tuple(joint_names),
        body_names=robot.body_names,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joint_pos,
        joint_vel=_velocity(joint_pos, fps),
        body_pos_w=body_pos,
        body_quat_w=body_quat,
        body_lin_vel_w=_velocity(body_pos, fps),
        body_ang_vel_w=quat.angular_velocity(body_quat, fps),
        source=source,
        license=license,
        **objects,
    ).validate(joint_names=robot.joint_names, body_names=robot.body_names)


def resampled_clip(
    robot: Robot,
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    joints: np.ndarray,
    *,
    fps_in: float,
    fps_out: float,
    source: str,
) -> MotionClip:
    """A clip at ``fps_out`` from root poses (wxyz) and joints (the robot's order) at ``fps_in``:
    linear interpolation, slerp for the root orientation, then forward kinematics."""
    t_in = np.arange(len(root_pos)) / fps_in
    t_out = np.arange(0.0, t_in[-1] + 1e-9, 1.0 / fps_out)
    idx = np.clip(np.searchsorted(t_in, t_out, side="right") - 1, 0, len(root_pos) - 2)
    s = (t_out - t_in[idx]) * fps_in
    lerp = lambda x: x[idx] + (x[idx + 1] - x[idx]) * s[:, None]  # noqa: E731
    return clip_from_joints(
        robot,
        fps=fps_out,
        root_pos=lerp(root_pos),
        root_quat=quat.slerp(root_quat[idx], root_quat[idx + 1], s),
        joint_pos=lerp(joints),
        joint_names=robot.joint_names,
        source=source,
    )


def posed_frames(model: mujoco.MjModel, clip: MotionClip) -> Iterator[tuple[int, mujoco.MjData]]:
    """Each frame ``t`` of ``clip`` posed in ``model`` (its free root joint and the clip's joints by
    name), with kinematics and the subtree CoMs computed: the one loop the clip checks share."""
    data = mujoco.MjData(model)
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    root = int(model.jnt_qposadr[free])
    adr = [model.jnt_qposadr[model.joint(n).id] for n in clip.joint_names]
    for t in range(clip.num_frames):
        data.qpos[root : root + 3], data.qpos[root + 3 : root + 7] = clip.root_pos[t], clip.root_quat[t]
        data.qpos[adr] = clip.joint_pos[t]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        yield t, data
