"""The DragMesh-2 scene: floor, one articulated object at the origin, the hand mounted at its grasp.

The hand's mount frame (the parent of ``right_wrist``) is placed at the nominal grasp with its z
axis along the part's joint axis (revolute) or the handle's axis (prismatic), so the reference
grasp sits at zero wrist translation and rz = ry = 0, and opening a door turns only ``rz``.

Sensors the task reads: joint position and velocity of the 51 hand DoF and the part joint, the
handle site's pose, the palm site's position, and contact between six logical hand bodies (palm
and the five fingers) and two object parts (``handle``, ``part``); distances only to the handle.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.assets.articulated.objects import ObjectInfo
from contactmimic.assets.smplx_hand import FINGERS, HandCfg, finger_links
from contactmimic.contact.spec import ContactSpec, add_contact_sensors
from contactmimic.sim.spec import add_frame_sensors, add_joint_sensors, attach, rotation_to_quat, scene_spec

OBJECT_PREFIX = "obj/"
MOUNT_BODY = "hand_mount"
TIMESTEP = 0.002
HANDLE_FRICTION = 5.0
"""Sliding friction of the handle's geoms: the reference's "friction 5" is the handle's shape
friction (MuJoCo takes the larger of the two geoms' coefficients, so the grip's is 5)."""
GRASP_GAP = 0.003
"""Metres between the open fingers and the bar when the hand is placed, before the fingers close."""
SITE_TO_HAND = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Hand axes in the handle site's frame: fingers along -z_site, the hand's y along the handle, palm
normal (-z_hand) into the face (-x_site)."""


@dataclass(frozen=True)
class Mount:
    """Pose of the hand's mount frame in the world."""

    pos: np.ndarray
    rot: np.ndarray

    @property
    def quat(self) -> list[float]:
        return rotation_to_quat(self.rot)


def object_frames(
    object_spec: mujoco.MjSpec, info: ObjectInfo, q: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(handle site position, handle site rotation 3x3, joint axis) in the object frame at joint value q."""
    model = object_spec.copy().compile()
    data = mujoco.MjData(model)
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, info.joint)
    data.qpos[model.jnt_qposadr[jid]] = q
    mujoco.mj_kinematics(model, data)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, info.handle_site)
    return data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy(), data.xaxis[jid].copy()


def nominal_grasp(
    hand: HandCfg, info: ObjectInfo, site_pos: np.ndarray, site_rot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World wrist (position, rotation) that lays the handle across the proximal phalanges, just
    below them (palm side), centred on the middle finger, with the fingers open."""
    hl = hand.hand_length
    ratios = hand_mod.SEGMENT_RATIOS["middle"]
    bar_in_hand = np.array(
        [(ratios[0] + 0.5 * ratios[1]) * hl, 0.0, -(hand_mod.RADIUS_RATIOS[0] * hl + info.handle_radius + GRASP_GAP)]
    )
    rot = site_rot @ SITE_TO_HAND
    return site_pos - rot @ bar_in_hand, rot


def mount_for(hand_rot: np.ndarray, hand_pos: np.ndarray, joint_axis: np.ndarray, prismatic: bool) -> Mount:
    """Mount at the grasp with z along the joint axis (revolute) or the hand's y (prismatic)."""
    z = hand_rot[:, 1] if prismatic else joint_axis / np.linalg.norm(joint_axis)
    x = hand_rot[:, 0] - (hand_rot[:, 0] @ z) * z
    x /= np.linalg.norm(x)
    return Mount(pos=hand_pos.copy(), rot=np.column_stack([x, np.cross(z, x), z]))


def hand_contact_spec(info: ObjectInfo, prefix: str = OBJECT_PREFIX) -> ContactSpec:
    bodies = {"palm": (hand_mod.WRIST,)} | {finger: finger_links(finger) for finger in FINGERS}
    parts = {"handle": tuple(prefix + g for g in info.handle_geoms), "part": tuple(prefix + g for g in info.part_geoms)}
    return ContactSpec(bodies=bodies, parts=parts, distance_parts=("handle",))


def articulated_spec(
    object_spec: mujoco.MjSpec,
    info: ObjectInfo,
    mount: Mount,
    hand: HandCfg | None = None,
    *,
    timestep: float = TIMESTEP,
) -> mujoco.MjSpec:
    """The task scene with every sensor the task reads."""
    hand = hand or HandCfg()
    scene = scene_spec(timestep=timestep, name=f"articulated_{info.name}")
    scene.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    scene.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    scene.option.impratio = 10.0
    scene.visual.global_.offwidth = 1280
    scene.visual.global_.offheight = 720
    attach(scene, object_spec.copy(), prefix=OBJECT_PREFIX)
    for name in info.handle_geoms:
        geom = scene.geom(OBJECT_PREFIX + name)
        geom.friction = [HANDLE_FRICTION, geom.friction[1], geom.friction[2]]
    mount_body = scene.worldbody.add_body(name=MOUNT_BODY, pos=mount.pos.tolist(), quat=mount.quat)
    hand_mod.add_hand(scene, mount_body, hand)
    add_joint_sensors(scene, [*list(hand_mod.JOINT_NAMES), OBJECT_PREFIX + info.joint])
    add_frame_sensors(scene, [OBJECT_PREFIX + info.handle_site], of="site")
    add_frame_sensors(scene, [hand_mod.PALM_SITE], of="site", kinds=("pos",))
    add_contact_sensors(scene, hand_contact_spec(info))
    return scene
