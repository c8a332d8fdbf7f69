"""A procedural right hand with the SMPL-X hand topology: a 6-DoF floating wrist and 15 finger links
of 3 hinge DoF each, 51 PD-actuated DoF in all.

Why procedural: the study drives an SMPL-X/MANO hand, whose model files are licensed and cannot be
fetched here. We keep what the policy sees (the SMPL-X joint tree, names and DoF count) and build
the geometry from anthropometric ratios, scaled by one parameter, the hand length (wrist crease to
the tip of the middle finger).

Hand frame (the ``right_wrist`` body): origin at the wrist, +x toward the fingertips, +y toward the
thumb, palm facing -z (a right hand held palm down). Bodies carry the SMPL-X joint names
(``right_wrist``, ``right_index1`` .. ``right_thumb3``); each finger body has three hinges named
``<body>_abd`` (about +z, + toward the thumb side), ``<body>_flex`` (about +y, + curls toward the
palm) and ``<body>_twist`` (about the bone, +x). The wrist has slides ``right_wrist_tx/ty/tz`` along
the mount frame's axes, then hinges ``right_wrist_rz``, ``right_wrist_ry``, ``right_wrist_rx``
(intrinsic z-y-x). ``ry`` is limited to +-1.2 rad, so the chain never reaches its gimbal lock at
+-pi/2; the task mounts the hand so that the part's joint axis is the mount's z: the grasp then
sits at rz = ry = 0 and opening a door turns only rz.

Effective DoF, stated honestly: anatomically some axes barely move. We keep every axis (51 DoF, as
SMPL-X has) but give the near-locked ones a +-5 degree range (``NEAR_LOCKED``): finger twist at
every joint, abduction at PIP/DIP, twist and abduction at the thumb IP, twist at the thumb MCP.
What remains free: per finger MCP flex + abd, PIP flex, DIP flex (4 x 4 = 16), thumb CMC flex +
abd + twist (opposition), MCP flex + abd, IP flex (6), wrist 6: 28 effective DoF.

Segment lengths are Buchholz, Armstrong & Goldstein (1992), "Anthropometric data for describing
the kinematics of the human hand", Ergonomics 35(3), as fractions of hand length. Capsule radii and
palm breadth/thickness are rounded fractions of hand length in line with ANSUR-type finger and
hand breadth data (about 20 mm finger breadth at the PIP for a 190 mm hand); they are
approximations, not measured values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.errors import check
from contactmimic.sim.spec import add_pd_actuator, rotation_to_quat

SIDE = "right"
FINGERS = ("index", "middle", "ring", "pinky", "thumb")
WRIST = f"{SIDE}_wrist"
PALM_SITE = "palm"
"""A site on the palmar face, centred across the palm, under the metacarpal heads (where a power
grasp holds a bar): the point palm-to-handle distances are measured from."""
PALM_SITE_X = 0.9
"""Palm site position along the palm, as a fraction of the middle metacarpal length."""

# Buchholz et al. (1992): segment length / hand length. Fingers: (metacarpal, proximal, middle,
# distal); thumb: (metacarpal, proximal, distal).
SEGMENT_RATIOS = {
    "index": (0.463, 0.245, 0.143, 0.097),
    "middle": (0.446, 0.266, 0.170, 0.108),
    "ring": (0.421, 0.244, 0.165, 0.107),
    "pinky": (0.414, 0.204, 0.117, 0.093),
    "thumb": (0.251, 0.196, 0.158),
}
RADIUS_RATIOS = (0.050, 0.045, 0.040)
"""Capsule radius / hand length of links 1, 2, 3 of the four fingers."""
THUMB_RADIUS_RATIOS = (0.065, 0.055, 0.048)
PALM_BREADTH_RATIO = 0.45
PALM_THICKNESS_RATIO = 0.14
FINGER_Y = {"index": 0.375, "middle": 0.125, "ring": -0.125, "pinky": -0.375}
"""MCP lateral offset as a fraction of palm breadth (+y is the thumb side)."""

NEAR_LOCKED = 0.087
"""+- this many radians (5 degrees) on axes that barely move anatomically."""
# (abd, flex, twist) ranges in radians per link index 1, 2, 3.
FINGER_RANGES = (
    ((-0.35, 0.35), (-0.35, 1.57), (-NEAR_LOCKED, NEAR_LOCKED)),  # MCP: +-20 deg abd, -20..90 deg flex
    ((-NEAR_LOCKED, NEAR_LOCKED), (0.0, 1.75), (-NEAR_LOCKED, NEAR_LOCKED)),  # PIP: 0..100 deg flex
    ((-NEAR_LOCKED, NEAR_LOCKED), (0.0, 1.40), (-NEAR_LOCKED, NEAR_LOCKED)),  # DIP: 0..80 deg flex
)
THUMB_RANGES = (
    ((-0.50, 0.70), (-0.35, 0.90), (-0.35, 0.35)),  # CMC: abd, flex, opposition twist
    ((-0.20, 0.20), (0.0, 1.00), (-NEAR_LOCKED, NEAR_LOCKED)),  # MCP
    ((-NEAR_LOCKED, NEAR_LOCKED), (-0.20, 1.40), (-NEAR_LOCKED, NEAR_LOCKED)),  # IP
)
AXES = (("abd", (0.0, 0.0, 1.0)), ("flex", (0.0, 1.0, 0.0)), ("twist", (1.0, 0.0, 0.0)))
WRIST_SLIDES = ("tx", "ty", "tz")
WRIST_HINGES = ("rz", "ry", "rx")
WRIST_SLIDE_RANGE = 1.0
WRIST_HINGE_RANGES = {"rz": (-2.6, 2.6), "ry": (-1.2, 1.2), "rx": (-2.6, 2.6)}
THUMB_BASE_YAW = 0.8
"""Radians: the thumb metacarpal points between the fingers (+x) and the thumb side (+y) ..."""
THUMB_BASE_ROLL = -math.pi / 4
"""... rolled so that its flexion curls it under the palm, toward the fingers (opposition)."""
HAND_CONTYPE, HAND_CONAFFINITY = 1, 2
"""Collision bits: hand geoms collide with objects (contype 2, conaffinity 1) and the floor, never
with each other."""


def finger_links(finger: str) -> tuple[str, str, str]:
    """The SMPL-X body names of one finger, proximal to distal."""
    check(finger in FINGERS, f"Unknown finger {finger!r}; valid: {', '.join(FINGERS)}.")
    return tuple(f"{SIDE}_{finger}{i}" for i in (1, 2, 3))  # type: ignore[return-value]


FINGER_LINKS = tuple(link for finger in FINGERS for link in finger_links(finger))
WRIST_JOINTS = tuple(f"{WRIST}_{a}" for a in WRIST_SLIDES + WRIST_HINGES)
FINGER_JOINTS = tuple(f"{link}_{axis}" for link in FINGER_LINKS for axis, _ in AXES)
JOINT_NAMES = WRIST_JOINTS + FINGER_JOINTS
"""All 51 hand DoF in actuator (and action) order: 6 wrist, then 15 links x (abd, flex, twist)."""


@dataclass(frozen=True)
class HandCfg:
    """Size and actuation of the hand."""

    hand_length: float = 0.19
    """Metres from the wrist crease to the middle fingertip (a typical adult hand is 0.17-0.21)."""
    density: float = 1100.0
    """kg/m^3 of every link (soft tissue and bone); the hand floats by gravity compensation."""
    slide_kp: float = 20000.0
    """N/m of the wrist translation PD. Under the task's relative actions (target = q + 0.05 a) the
    force against a stop is kp x 0.05 x |a|: this kp makes |a| = 1 exactly the effort limit, so force
    follows |a| linearly (the reference: kp 1e5, 1000 N, saturating at |a| = 0.2)."""
    slide_damping: float = 60.0
    slide_force: float = 1000.0
    """N, the reference's effort limit of the wrist slides."""
    hinge_kp: float = 2000.0
    """N m/rad of the wrist rotation PD (|a| = 1 gives ``hinge_torque``)."""
    hinge_damping: float = 2.0
    hinge_torque: float = 100.0
    """N m (the reference: kp 5e3, 300 N m). Lower here because MuJoCo's explicit PD at 500 Hz is
    stable only for kp / (inertia + armature) below about (2 / dt)^2: 2000 on the wrist's 0.014 kg m^2."""
    finger_kp: float = 100.0
    """N m/rad of every finger PD (|a| = 1 gives ``finger_torque``; the reference: kp 8e3, 5 N m,
    saturating at |a| = 0.0125, which an explicit PD at 500 Hz cannot hold stably)."""
    finger_damping: float = 0.15
    finger_torque: float = 5.0
    """N m, the reference's finger effort limit."""
    finger_armature: float = 0.002
    wrist_armature: float = 0.01
    friction: float = 1.2
    """Sliding friction of the skin."""

    def __post_init__(self) -> None:
        check(0.1 <= self.hand_length <= 0.3, f"hand_length must be in [0.1, 0.3] m, got {self.hand_length}.")
        for name in ("density", "slide_kp", "hinge_kp", "finger_kp", "slide_force", "hinge_torque", "finger_torque"):
            check(getattr(self, name) > 0, f"HandCfg.{name} must be > 0, got {getattr(self, name)}.")


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def _add_hinges(spec: mujoco.MjSpec, body: mujoco.MjsBody, ranges, cfg: HandCfg) -> None:
    for (axis_name, axis), rng in zip(AXES, ranges, strict=True):
        name = f"{body.name}_{axis_name}"
        body.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(axis),
            range=list(rng),
            damping=cfg.finger_damping,
            armature=cfg.finger_armature,
        )
        add_pd_actuator(spec, joint=name, kp=cfg.finger_kp, ctrlrange=rng, force=cfg.finger_torque)


def _add_capsule_link(body: mujoco.MjsBody, length: float, radius: float, cfg: HandCfg) -> None:
    # the capsule ends short of the next joint by its radius, so neighbouring links do not overlap
    body.add_geom(
        name=body.name,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=[radius, 0, 0],
        fromto=[0, 0, 0, max(length - radius, 1e-3), 0, 0],
        density=cfg.density,
        friction=[cfg.friction, 0.02, 0.002],
        contype=HAND_CONTYPE,
        conaffinity=HAND_CONAFFINITY,
        condim=4,
        rgba=[0.85, 0.68, 0.58, 1.0],
    )


def _add_finger(spec: mujoco.MjSpec, palm: mujoco.MjsBody, finger: str, cfg: HandCfg) -> None:
    hl = cfg.hand_length
    ratios = SEGMENT_RATIOS[finger]
    if finger == "thumb":
        lengths = [r * hl for r in ratios]
        radii = [r * hl for r in THUMB_RADIUS_RATIOS]
        ranges = THUMB_RANGES
        base = [0.12 * hl, 0.5 * PALM_BREADTH_RATIO * hl * 0.8, -0.25 * PALM_THICKNESS_RATIO * hl]
        quat = rotation_to_quat(_rot("z", THUMB_BASE_YAW) @ _rot("x", THUMB_BASE_ROLL))
    else:
        lengths = [r * hl for r in ratios[1:]]
        radii = [r * hl for r in RADIUS_RATIOS]
        ranges = FINGER_RANGES
        base = [ratios[0] * hl, FINGER_Y[finger] * PALM_BREADTH_RATIO * hl, 0.0]
        quat = [1.0, 0.0, 0.0, 0.0]
    parent = palm
    for i, (link, length, radius, rng) in enumerate(zip(finger_links(finger), lengths, radii, ranges, strict=True)):
        pos = base if i == 0 else [lengths[i - 1], 0.0, 0.0]
        body = parent.add_body(name=link, pos=pos, quat=quat if i == 0 else [1, 0, 0, 0], gravcomp=1.0)
        _add_hinges(spec, body, rng, cfg)
        _add_capsule_link(body, length, radius, cfg)
        parent = body
    parent.add_site(name=f"{finger}_tip", pos=[lengths[-1], 0.0, 0.0], size=[0.004, 0, 0])


def hand_spec(cfg: HandCfg | None = None) -> mujoco.MjSpec:
    """The hand alone as an ``MjSpec`` whose worldbody holds one body, ``right_wrist``."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = "right_hand"
    add_hand(spec, spec.worldbody, cfg)
    return spec


def add_hand(spec: mujoco.MjSpec, mount: mujoco.MjsBody, cfg: HandCfg | None = None) -> mujoco.MjsBody:
    """Build the hand into ``spec`` under the ``mount`` body (its wrist joints move it relative to
    the mount), with its actuators; returns the ``right_wrist`` body. Built in place rather than
    attached so every name stays exactly the SMPL-X one, with no prefix."""
    cfg = cfg or HandCfg()
    hl = cfg.hand_length
    wrist = mount.add_body(name=WRIST, gravcomp=1.0)
    for axis_name, axis in zip(WRIST_SLIDES, np.eye(3), strict=True):
        name = f"{WRIST}_{axis_name}"
        wrist.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis.tolist(),
            range=[-WRIST_SLIDE_RANGE, WRIST_SLIDE_RANGE],
            damping=cfg.slide_damping,
            armature=cfg.wrist_armature,
        )
        add_pd_actuator(
            spec, joint=name, kp=cfg.slide_kp, ctrlrange=(-WRIST_SLIDE_RANGE, WRIST_SLIDE_RANGE), force=cfg.slide_force
        )
    for axis_name in WRIST_HINGES:
        name = f"{WRIST}_{axis_name}"
        axis = {"rz": [0, 0, 1], "ry": [0, 1, 0], "rx": [1, 0, 0]}[axis_name]
        rng = WRIST_HINGE_RANGES[axis_name]
        wrist.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=axis,
            range=list(rng),
            damping=cfg.hinge_damping,
            armature=cfg.wrist_armature,
        )
        add_pd_actuator(spec, joint=name, kp=cfg.hinge_kp, ctrlrange=rng, force=cfg.hinge_torque)
    breadth, thickness = PALM_BREADTH_RATIO * hl, PALM_THICKNESS_RATIO * hl
    palm_length = SEGMENT_RATIOS["middle"][0] * hl
    wrist.add_geom(
        name="palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[palm_length / 2, 0, 0],
        size=[palm_length / 2, breadth / 2, thickness / 2],
        density=cfg.density,
        friction=[cfg.friction, 0.02, 0.002],
        contype=HAND_CONTYPE,
        conaffinity=HAND_CONAFFINITY,
        condim=4,
        rgba=[0.85, 0.68, 0.58, 1.0],
    )
    wrist.add_site(name=PALM_SITE, pos=[palm_length * PALM_SITE_X, 0.0, -thickness / 2], size=[0.005, 0, 0])
    for finger in FINGERS:
        _add_finger(spec, wrist, finger, cfg)
    return wrist


def wrist_qpos_from_pose(pos_mount: np.ndarray, rot_mount: np.ndarray) -> np.ndarray:
    """(6,) wrist joint values (tx, ty, tz, rz, ry, rx) that put the wrist at ``pos_mount`` with
    orientation ``rot_mount`` (3x3), both in the mount frame: the exact inverse of the joint chain
    (translation, then intrinsic z-y-x rotation). Raises when ``ry`` would leave its range."""
    rot = np.asarray(rot_mount, dtype=float)
    ry = math.asin(float(np.clip(-rot[2, 0], -1.0, 1.0)))
    rz = math.atan2(rot[1, 0], rot[0, 0])
    rx = math.atan2(rot[2, 1], rot[2, 2])
    lo, hi = WRIST_HINGE_RANGES["ry"]
    check(
        lo <= ry <= hi,
        f"wrist pose needs ry = {ry:.3f} rad, outside [{lo}, {hi}]; mount the hand closer to the grasp orientation.",
    )
    return np.array([*np.asarray(pos_mount, dtype=float), rz, ry, rx])
