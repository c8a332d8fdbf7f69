"""Built-in clips: motions the tests and the CPU demo can use without any downloaded data.

``sitting_clip``: the G1 stands in front of a chair, feet planted, sits down on it over about 2 s
(leaning forward to keep its balance, knees over the toes, arms reaching forward), straightens
up on the seat (thighs level, shanks vertical) and stays seated; 4 s at 50 fps; the chair's seat
top at 0.32 m, so the seated pelvis and hips rest on it. The clip passes ``motion.balance``.
Contact labels are derived from the geometry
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
LEAN_MARGIN = 0.0
"""Where the CoM is held while the pelvis is off the seat: this far (m) ahead of the ankles' midpoint."""
CHAIR = PropCfg("chair", width=0.5, depth=0.3, height=0.32, backrest_height=0.4, thickness=0.03)
CHAIR_POS = (-0.05, 0.0, 0.0)
FPS = 50.0


def chair_scene_spec() -> tuple[mujoco.MjSpec, ContactSpec]:
    """G1 and the chair, with the contact sensors of 12 bodies x the chair's 3 parts."""
    return tracking_scene_spec([CHAIR], [(np.asarray(CHAIR_POS), np.array([1.0, 0.0, 0.0, 0.0]))])


def _sole_centre(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(3,) the mean of the two ankle-roll links' positions (the feet), world."""
    return 0.5 * (data.body("left_ankle_roll_link").xpos + data.body("right_ankle_roll_link").xpos)


def _pose(
    model: mujoco.MjModel, base: np.ndarray, joints: dict[str, float], lean: float, feet: np.ndarray | None
) -> tuple[np.ndarray, mujoco.MjData]:
    """``base`` with the sagittal joints of both legs and arms set, the pelvis pitched forward by
    ``lean`` (rad), and, with ``feet`` given, the root moved so the feet stay at ``feet``."""
    qpos = base.copy()
    for side in ("left", "right"):
        for joint, value in joints.items():
            qpos[model.jnt_qposadr[model.joint(f"{side}_{joint}_joint").id]] = value
    qpos[3:7] = [np.cos(lean / 2), 0.0, np.sin(lean / 2), 0.0]
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    if feet is not None:
        qpos[:3] += feet - _sole_centre(model, data)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
    return qpos, data


def _com_x(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    mujoco.mj_comPos(model, data)
    return float(data.subtree_com[model.body("pelvis").id, 0])


def sitting_qpos(model: mujoco.MjModel, frames: int = 200, descent: int = 100, settle: int = 25) -> np.ndarray:
    """(frames, nq) the sitting motion as full model states, one a body can perform.

    The feet stay planted where the seated pose has them. Over ``descent`` frames the knees bend,
    the shanks tilt forward and back (the knees move over the toes, as people sit), the arms reach
    forward, and the pelvis pitches forward just enough to keep the centre of mass over the feet
    (found by bisection per frame) until the pelvis reaches the seat; flat feet set the hips
    (hip = -(knee + ankle + lean)). Seated, the lean returns to upright over ``settle`` frames.
    """
    base = home_qpos(model)
    base[:3] = [0.0, 0.0, SIT_ROOT_Z]
    seated = {**SIT_POSE}
    _, data = _pose(model, base, seated, 0.0, None)
    feet = _sole_centre(model, data)
    home = {j: float(home_qpos(model)[model.jnt_qposadr[model.joint(f"left_{j}_joint").id]]) for j in SIT_POSE}
    out = np.zeros((frames, model.nq))
    lean, seated_at = 0.0, None
    for i in range(frames):
        s = min(i / (descent - 1), 1.0)
        s = s * s * (3 - 2 * s)  # smoothstep: starts and ends at rest
        arms = min(1.0, 3.0 * s)
        knee = home["knee"] + s * (SIT_POSE["knee"] - home["knee"])
        ankle = home["ankle_pitch"] + s * (SIT_POSE["ankle_pitch"] - home["ankle_pitch"]) - 0.35 * np.sin(np.pi * s)
        reach = {j: home[j] + arms * (SIT_POSE[j] - home[j]) for j in ("shoulder_pitch", "elbow")}
        joints = {"knee": knee, "ankle_pitch": ankle, **reach}

        def pose(theta: float, joints=joints, bend=knee + ankle):
            return _pose(model, base, joints | {"hip_pitch": -(bend + theta)}, theta, feet)

        if seated_at is None:
            lo, hi = 0.0, 1.2
            if _com_x(model, pose(0.0)[1]) < feet[0] + LEAN_MARGIN:
                for _ in range(30):  # the least forward lean that puts the CoM over the feet
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if _com_x(model, pose(mid)[1]) >= feet[0] + LEAN_MARGIN else (mid, hi)
                lean = hi
            else:
                lean = 0.0
            qpos, _ = pose(lean)
            if s >= 1.0 or qpos[2] <= SIT_ROOT_Z + 0.01:
                seated_at, lean_seated = i, lean
        else:  # on the seat: back to upright
            lean = lean_seated * max(0.0, 1.0 - (i - seated_at) / settle)
            qpos, _ = pose(lean)
        out[i] = qpos
    return out


@functools.cache
def sitting_clip() -> MotionClip:
    spec, _ = chair_scene_spec()
    model = spec.compile()
    qpos = sitting_qpos(model)
    robot = Robot.from_model(model)
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names])
    clip = clip_from_joints(
        robot,
        fps=FPS,
        root_pos=qpos[:, :3],
        root_quat=qpos[:, 3:7],
        joint_pos=qpos[:, adr],
        joint_names=robot.joint_names,
        source="contactmimic built-in synthetic sitting clip",
        license="Apache-2.0",
    )
    return label_clip(clip, [CHAIR], {CHAIR.body_name: CHAIR_POS})
