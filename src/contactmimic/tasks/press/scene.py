"""The press scene: floor, a fixed block (``base`` box with a ``pad`` on top) and a 2-link arm.

Geometry (metres, world frame, arm in the x-z plane): shoulder hinge at (0, 0, 0.5) about +y,
upper arm 0.35, forearm 0.35, fingertip sphere of radius 0.02 at the forearm's end. The block's
base is 0.2 x 0.2 x 0.1 centred at (0.5, 0, 0.05); the pad is 0.1 x 0.1 x 0.02 on top of it, so
its top face is at z = 0.12. Joint angles q = (shoulder, elbow) put the tip at
x = L1 cos q1 + L2 cos(q1 + q2), z = 0.5 - L1 sin q1 - L2 sin(q1 + q2).
"""

from __future__ import annotations

import math

import mujoco

from contactmimic.contact.spec import ContactSpec, add_contact_sensors
from contactmimic.envs.config import Scene
from contactmimic.sim.spec import (
    add_actuator_force_sensors,
    add_frame_sensors,
    add_joint_sensors,
    add_pd_actuator,
    scene_spec,
)

SHOULDER_POS = (0.0, 0.0, 0.5)
LINK_LENGTH = 0.35
TIP_RADIUS = 0.02
BLOCK_POS = (0.5, 0.0, 0.0)
BASE_HALF = (0.1, 0.1, 0.05)
PAD_HALF = (0.05, 0.05, 0.01)
PAD_TOP_Z = 2 * BASE_HALF[2] + 2 * PAD_HALF[2]
JOINTS = ("shoulder", "elbow")
ACTUATORS = ("shoulder", "elbow")
HOME_TIP_HEIGHT = 0.05
"""At home the fingertip hovers this far above the pad (surface to surface)."""

PRESS_CONTACT = ContactSpec(bodies={"tip": ("tip",)}, parts={"pad": ("pad",), "base": ("base",)})


def tip_position(q1: float, q2: float) -> tuple[float, float]:
    """(x, z) of the fingertip centre for joint angles (q1, q2)."""
    x = LINK_LENGTH * math.cos(q1) + LINK_LENGTH * math.cos(q1 + q2)
    z = SHOULDER_POS[2] - LINK_LENGTH * math.sin(q1) - LINK_LENGTH * math.sin(q1 + q2)
    return x, z


def tip_inverse_kinematics(x: float, z: float) -> tuple[float, float]:
    """Joint angles (elbow-down branch, q2 >= 0) that put the fingertip centre at (x, z)."""
    dx, dz = x - SHOULDER_POS[0], SHOULDER_POS[2] - z
    r2 = dx * dx + dz * dz
    c2 = (r2 - 2 * LINK_LENGTH**2) / (2 * LINK_LENGTH**2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"({x}, {z}) is out of the arm's reach ({2 * LINK_LENGTH} m from the shoulder).")
    q2 = math.acos(c2)
    q1 = math.atan2(dz, dx) - math.atan2(LINK_LENGTH * math.sin(q2), LINK_LENGTH * (1 + math.cos(q2)))
    return q1, q2


def _arm(spec: mujoco.MjSpec, *, kp: float, damping: float) -> None:
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    upper = spec.worldbody.add_body(name="upper_arm", pos=list(SHOULDER_POS))
    upper.add_joint(name="shoulder", type=hinge, axis=[0, 1, 0], range=[-1.0, 2.0], damping=damping, armature=0.01)
    upper.add_geom(
        type=capsule, fromto=[0, 0, 0, LINK_LENGTH, 0, 0], size=[0.025, 0, 0], mass=0.5, rgba=[0.3, 0.5, 0.8, 1.0]
    )
    fore = upper.add_body(name="forearm", pos=[LINK_LENGTH, 0, 0])
    fore.add_joint(name="elbow", type=hinge, axis=[0, 1, 0], range=[0.0, 2.6], damping=damping, armature=0.01)
    fore.add_geom(
        type=capsule,
        fromto=[0, 0, 0, LINK_LENGTH - TIP_RADIUS, 0, 0],
        size=[0.02, 0, 0],
        mass=0.4,
        rgba=[0.3, 0.5, 0.8, 1.0],
    )
    tip = fore.add_body(name="tip", pos=[LINK_LENGTH, 0, 0])
    tip.add_geom(
        name="tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TIP_RADIUS, 0, 0], mass=0.05, rgba=[0.9, 0.4, 0.2, 1.0]
    )
    for joint, ctrlrange in zip(JOINTS, ([-1.0, 2.0], [0.0, 2.6]), strict=True):
        add_pd_actuator(spec, joint=joint, kp=kp, ctrlrange=ctrlrange, force=40.0)


def _block(spec: mujoco.MjSpec) -> None:
    block = spec.worldbody.add_body(name="block", pos=list(BLOCK_POS))
    box = mujoco.mjtGeom.mjGEOM_BOX
    block.add_geom(name="base", type=box, size=list(BASE_HALF), pos=[0, 0, BASE_HALF[2]], rgba=[0.6, 0.6, 0.5, 1])
    block.add_geom(
        name="pad", type=box, size=list(PAD_HALF), pos=[0, 0, 2 * BASE_HALF[2] + PAD_HALF[2]], rgba=[0.2, 0.8, 0.3, 1]
    )


def press_spec(*, kp: float = 60.0, damping: float = 1.0, timestep: float = 0.002) -> mujoco.MjSpec:
    """The press scene as an ``MjSpec``, with every sensor the task reads."""
    spec = scene_spec(timestep=timestep, name="press")
    _arm(spec, kp=kp, damping=damping)
    _block(spec)
    add_joint_sensors(spec, JOINTS)
    add_actuator_force_sensors(spec, ACTUATORS)
    add_frame_sensors(spec, ["tip"])
    add_contact_sensors(spec, PRESS_CONTACT)
    home_q = list(tip_inverse_kinematics(BLOCK_POS[0], PAD_TOP_Z + TIP_RADIUS + HOME_TIP_HEIGHT))
    spec.add_key(name="home", qpos=home_q, ctrl=home_q)
    return spec


def build_press_scene() -> Scene:
    return Scene(model=press_spec().compile(), contact=PRESS_CONTACT, actuators=ACTUATORS)
