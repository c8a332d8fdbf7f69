"""Built-in clips: motions the tests and the CPU demo can use without any downloaded data.

``sitting_clip``: the G1 stands 0.35 m in front of a chair, sits down on it over 2 s (thighs level,
shanks vertical, arms reaching forward) and stays seated 2 s; 50 fps; the chair's seat top at
0.32 m, so the seated pelvis and hips rest on it. Contact labels are derived from the geometry
(``motion.labels``), per logical contact body and chair part, with the nearest points on the part
(world) and on the body (in its frame link) for the contact-distance reward.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from contactmimic.assets.g1.robot import home_qpos
from contactmimic.assets.props import PropCfg
from contactmimic.contact.spec import ContactSpec
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import Robot, clip_from_joints
from contactmimic.motion.scene import label_clip, tracking_scene_spec

SIT_POSE = {"hip_pitch": -1.55, "knee": 1.55, "ankle_pitch": 0.0, "shoulder_pitch": -0.9, "elbow": 0.6}
SIT_ROOT_Z = 0.462
START_X = 0.35
CHAIR = PropCfg("chair", width=0.5, depth=0.3, height=0.32, backrest_height=0.4, thickness=0.03)
CHAIR_POS = (-0.05, 0.0, 0.0)
FPS = 50.0


def chair_scene_spec() -> tuple[mujoco.MjSpec, ContactSpec]:
    """G1 and the chair, with the contact sensors of 12 bodies x the chair's 3 parts."""
    return tracking_scene_spec([CHAIR], [(np.asarray(CHAIR_POS), np.array([1.0, 0.0, 0.0, 0.0]))])


def sitting_qpos(model: mujoco.MjModel, frames: int = 200, descent: int = 100) -> np.ndarray:
    """(frames, nq) the sitting motion as full model states."""
    stand = home_qpos(model)
    stand[0] = START_X
    sit = stand.copy()
    sit[0], sit[2] = 0.0, SIT_ROOT_Z
    for side in ("left", "right"):
        for joint, value in SIT_POSE.items():
            sit[model.jnt_qposadr[model.joint(f"{side}_{joint}_joint").id]] = value
    s = np.clip(np.arange(frames) / (descent - 1), 0.0, 1.0)
    s = s * s * (3 - 2 * s)  # smoothstep: starts and ends at rest
    return stand + s[:, None] * (sit - stand)


@functools.cache
def sitting_clip() -> MotionClip:
    spec, _ = chair_scene_spec()
    model = spec.compile()
    qpos = sitting_qpos(model)
    robot = Robot.from_model(model)
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names])
    clip = clip_from_joints(robot, fps=FPS, root_pos=qpos[:, :3], root_quat=qpos[:, 3:7], joint_pos=qpos[:, adr],
                            joint_names=robot.joint_names, source="contactmimic built-in synthetic sitting clip",
                            license="Apache-2.0")
    return label_clip(clip, [CHAIR], {CHAIR.body_name: CHAIR_POS})
