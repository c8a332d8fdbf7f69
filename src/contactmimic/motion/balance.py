"""Can a body perform the clip? The quasi-static balance check: the robot's centre of mass, projected
on the floor, must stay over its support polygon, the convex hull of the feet's floor contacts and
of every labelled contact with a prop (a seat under the pelvis, a hand on the table: those carry
weight too).

Why quasi-static: the library motions are slow (minimum-jerk keyframes, <= 0.3 m/s^2 of CoM
acceleration), so the zero-moment point is within millimetres of the CoM's projection; holding a
CoM 9 cm behind the heels would need 2-4 m/s^2 of forward CoM acceleration, which no authored
profile has. A clip fails when the CoM stays outside by more than ``TOLERANCE`` for longer than
``MAX_OUTSIDE_S``; an imported clip gets the same check as a warning.

The support points are the ends of the G1's sole geoms (their lowest points) that lie within
``FOOT_CONTACT_HEIGHT`` of the floor, and the labelled contact points on the parts
(``clip.contact_points_w``). Written here rather than taken from a library: the hull and the
signed distance are a few lines over scipy's ``ConvexHull``; the choice of support is the project's.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.assets.g1.robot import ROOT_JOINT, g1_spec
from contactmimic.assets.g1.sites import SOLE_GEOMS
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import posed_frames

FOOT_CONTACT_HEIGHT = 0.02
"""A sole geom's lowest point this close to the floor (m) supports the robot."""
TOLERANCE = 0.01
"""How far (m) outside the support the CoM may be without counting (the polygon is built from the
sole geoms' axis ends, about a centimetre inside the feet's true outline)."""
MAX_OUTSIDE_S = 0.2
"""The longest the CoM may stay outside the support (s) before a clip fails the check."""


@dataclass(frozen=True)
class BalanceCheck:
    max_outside_m: float
    """Largest distance (m) of the CoM's floor projection outside the support polygon (<= 0: inside)."""
    longest_outside_s: float
    """Longest stretch (s) with the CoM more than ``TOLERANCE`` outside the support."""
    passed: bool

    def as_dict(self) -> dict:
        return {
            "com_max_outside_m": self.max_outside_m,
            "com_longest_outside_s": self.longest_outside_s,
            "balance_passed": self.passed,
        }


def _geom_bottoms(model: mujoco.MjModel, data: mujoco.MjData, gid: int) -> np.ndarray:
    """(k, 3) the lowest points of a sphere or capsule geom (a capsule: under each end of its axis)."""
    pos, radius = data.geom_xpos[gid], float(model.geom_size[gid, 0])
    if model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis = data.geom_xmat[gid].reshape(3, 3)[:, 2] * float(model.geom_size[gid, 1])
        ends = np.stack([pos + axis, pos - axis])
    else:
        ends = pos[None]
    return ends - np.array([0.0, 0.0, radius])


def signed_distance(point: np.ndarray, support: np.ndarray) -> float:
    """Distance (m) of ``point`` (2,) outside the convex hull of ``support`` (k, 2); negative inside
    (minus the distance to the nearest edge); +inf without support."""
    return distance_to(support)(point)


def distance_to(support: np.ndarray):
    """``signed_distance`` to one support polygon as a function of the point (the hull built once)."""
    if len(support) == 0:
        return lambda point: float("inf")
    if len(support) < 3 or np.linalg.matrix_rank(support - support[0]) < 2:  # a point or a segment
        return lambda point: float(min(_segment_distance(point, a, b) for a in support for b in support))
    from scipy.spatial import ConvexHull

    hull = ConvexHull(support)
    normals, offsets0 = hull.equations[:, :2], hull.equations[:, 2]  # n . x + d <= 0 inside, unit n
    ring = support[hull.vertices]

    def distance(point: np.ndarray) -> float:
        offsets = normals @ point + offsets0
        if (offsets <= 0).all():
            return float(offsets.max())
        return float(min(_segment_distance(point, ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring))))

    return distance


def pulled_inside(com_xy: np.ndarray, support: np.ndarray, margin: float) -> np.ndarray | None:
    """(2,) the smallest move of ``com_xy`` toward the centre of ``support`` (k, 2) that puts it
    ``margin`` inside the support's hull, or None when it is already there (or there is no support)."""
    signed_distance = distance_to(support)
    if len(support) == 0 or signed_distance(com_xy) <= -margin:
        return None
    centre = support.mean(axis=0)
    lo, hi = 0.0, 1.0  # the smallest step toward the support's centre that puts the CoM inside by the margin
    if signed_distance(centre) > -margin:
        lo = 1.0
    for _ in range(20 if lo < 1.0 else 0):
        mid = 0.5 * (lo + hi)
        if signed_distance(com_xy + mid * (centre - com_xy)) <= -margin:
            hi = mid
        else:
            lo = mid
    return com_xy + hi * (centre - com_xy)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    s = 0.0 if not ab.any() else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + s * ab)))


def com_margin(clip: MotionClip, model: mujoco.MjModel | None = None, *, props: bool = True) -> np.ndarray:
    """(T,) the signed distance of the CoM's floor projection outside the support, per frame.

    ``props=False`` leaves the labelled prop contacts out of the support: whether the feet alone
    could hold the clip's posture, which is what a contact command of "off" asks of a seated motion
    (the robot keeps the keypoints and must not sit)."""
    model = model if model is not None else g1_spec().compile()
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    soles = [model.geom(f"{side}_{g}").id for side in ("left", "right") for g in SOLE_GEOMS]
    points = clip.contact_points_w  # (T, C, P, 3) on the parts, where labelled
    out = np.zeros(clip.num_frames)
    for t, data in posed_frames(model, clip):
        bottoms = np.concatenate([_geom_bottoms(model, data, g) for g in soles])
        support = [bottoms[bottoms[:, 2] < FOOT_CONTACT_HEIGHT, :2]]
        if props and points.size:
            labelled = clip.contact_labels[t]  # (C, P)
            support.append(points[t][labelled][:, :2])
        out[t] = signed_distance(data.subtree_com[root_body, :2], np.concatenate(support))
    return out


def longest_run(flags: np.ndarray) -> int:
    """The longest stretch of consecutive True values in a (T,) bool array."""
    longest = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        longest = max(longest, run)
    return longest


def check_balance(
    clip: MotionClip, *, tolerance: float = TOLERANCE, max_outside_s: float = MAX_OUTSIDE_S
) -> BalanceCheck:
    """Whether the clip keeps its CoM over its support (see the module docstring)."""
    margin = com_margin(clip)
    longest_s = longest_run(margin > tolerance) / clip.fps
    return BalanceCheck(
        max_outside_m=float(margin.max()), longest_outside_s=float(longest_s), passed=bool(longest_s <= max_outside_s)
    )


def required_cop(clip: MotionClip, model: mujoco.MjModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2) the centre of pressure on the floor that the clip's motion requires, and (T,) the
    vertical force (N) the ground must supply, from MuJoCo's inverse dynamics with every constraint
    off: the free joint's generalized force is then the external wrench the floor (and the props)
    must give. The CoP is where that wrench has no horizontal moment; it is the zero-moment point
    of the motion, which the quasi-static check (``com_margin``) takes to be the CoM's projection.
    Velocities by ``mj_differentiatePos`` between frames (averaged at each frame), accelerations by
    central differences. Frames where a prop carries weight have no single floor CoP; the caller
    leaves those out."""
    model = model if model is not None else g1_spec().compile()
    flags = int(model.opt.disableflags)
    model.opt.disableflags = flags | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # restored below
    try:
        return _required_cop(clip, model)
    finally:
        model.opt.disableflags = flags


def _required_cop(clip: MotionClip, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    free = model.joint(ROOT_JOINT).id
    root_q, root_v = int(model.jnt_qposadr[free]), int(model.jnt_dofadr[free])
    root_body = int(model.jnt_bodyid[free])
    adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in clip.joint_names]
    dt = 1.0 / clip.fps
    qpos = np.tile(model.qpos0, (clip.num_frames, 1))
    qpos[:, root_q : root_q + 3], qpos[:, root_q + 3 : root_q + 7] = clip.root_pos, clip.root_quat
    qpos[:, adr] = clip.joint_pos
    forward = np.zeros((clip.num_frames, model.nv))  # velocity from frame t to t + 1
    for t in range(clip.num_frames - 1):
        mujoco.mj_differentiatePos(model, forward[t], dt, qpos[t], qpos[t + 1])
    forward[-1] = forward[-2] if clip.num_frames > 1 else 0.0
    qvel = forward.copy()
    qvel[1:] = 0.5 * (forward[1:] + forward[:-1])
    qacc = np.gradient(qvel, dt, axis=0) if clip.num_frames > 1 else np.zeros_like(qvel)
    data = mujoco.MjData(model)
    cop, fz = np.zeros((clip.num_frames, 2)), np.zeros(clip.num_frames)
    for t in range(clip.num_frames):
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos[t], qvel[t], qacc[t]
        mujoco.mj_inverse(model, data)
        force_w = data.qfrc_inverse[root_v : root_v + 3]  # the free joint: force in the world frame ...
        torque_w = data.xmat[root_body].reshape(3, 3) @ data.qfrc_inverse[root_v + 3 : root_v + 6]  # ... torque local
        moment_o = torque_w + np.cross(data.xpos[root_body], force_w)  # about the world origin
        fz[t] = force_w[2]
        cop[t] = (-moment_o[1] / force_w[2], moment_o[0] / force_w[2])
    return cop, fz


def feet_support(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(k, 2) the support points of the soles on the floor in a posed frame (``FOOT_CONTACT_HEIGHT``)."""
    soles = [model.geom(f"{side}_{g}").id for side in ("left", "right") for g in SOLE_GEOMS]
    bottoms = np.concatenate([_geom_bottoms(model, data, g) for g in soles])
    return bottoms[bottoms[:, 2] < FOOT_CONTACT_HEIGHT, :2]


def cop_margin(clip: MotionClip, model: mujoco.MjModel | None = None) -> np.ndarray:
    """(T,) the signed distance (m) of the required CoP (``required_cop``) outside the feet's support,
    NaN in the frames with a labelled prop contact (a prop then carries part of the weight)."""
    model = model if model is not None else g1_spec().compile()
    cop, _ = required_cop(clip, model)
    on_prop = clip.contact_labels.any(axis=(1, 2)) if clip.contact_labels.size else np.zeros(clip.num_frames, bool)
    out = np.full(clip.num_frames, np.nan)
    for t, data in posed_frames(model, clip):
        if not on_prop[t]:
            out[t] = signed_distance(cop[t], feet_support(model, data))
    return out
