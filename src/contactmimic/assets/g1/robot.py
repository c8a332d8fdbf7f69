"""The Unitree G1 (29 DoF), built with ``mujoco.MjSpec`` from the facts table shipped with the
package (``data/g1_29dof_facts.json``; origin and licence in ``data/README.md``).

Why from a table: the official MJCF needs its meshes, which cannot be fetched here; the table holds
every number that defines the robot's dynamics (bodies, inertials, joints, primitive collision
geoms, motor facts), so the rebuilt model is the same robot for physics (33.341 kg; the table's
README states it matches the source's body placement to 1e-6 m).

Actuators are PD position servos with the table's stiffness and damping (armature-based:
stiffness = armature (2 pi 10 Hz)^2, damping = 2 x 2.0 x armature x 2 pi 10 Hz) and effort limits,
named as their joints, in the table's joint order (the order motion files use). Collision: robot
geoms have contype 1 and conaffinity 2, so they touch the floor and props but never each other.
Physics at 200 Hz (5 ms) under a 50 Hz policy.
"""

from __future__ import annotations

import functools
import json
from importlib import resources

import mujoco
import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.sim.spec import add_pd_actuator

TIMESTEP = 0.005
DECIMATION = 4
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 2
ROOT_JOINT = "floating_base_joint"
_GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
}


@functools.cache
def g1_facts() -> dict:
    """The facts table (parsed once)."""
    text = resources.files("contactmimic.assets.g1").joinpath("data/g1_29dof_facts.json").read_text()
    return json.loads(text)


def joint_order() -> list[str]:
    """The 29 actuated joints in the table's (and motion files') order."""
    return list(g1_facts()["joint_order"])


def body_names() -> list[str]:
    return [b["name"] for b in g1_facts()["bodies"]]


def collision_links() -> list[str]:
    """The links that carry collision geoms in the table (the others can never touch anything)."""
    return [b["name"] for b in g1_facts()["bodies"] if b.get("collision_geoms")]


def add_g1(spec: mujoco.MjSpec, parent: mujoco.MjsBody | None = None, *, facts: dict | None = None) -> mujoco.MjsBody:
    """Build the G1 into ``spec`` under ``parent`` (default: the worldbody) with its actuators;
    returns the ``pelvis`` body."""
    facts = facts or g1_facts()
    parent = parent or spec.worldbody
    built: dict[str, mujoco.MjsBody] = {}
    actuated = {}
    for body in facts["bodies"]:
        up = parent if body["parent"] is None else built.get(body["parent"])
        if up is None:
            raise ConfigError(f"G1 facts: body {body['name']!r} comes before its parent {body['parent']!r}.")
        inertial = body["inertial"]
        b = up.add_body(
            name=body["name"],
            pos=body["pos"],
            quat=body["quat"],
            mass=inertial["mass"],
            ipos=inertial["pos"],
            iquat=inertial["quat"],
            inertia=inertial["diaginertia"],
            explicitinertial=True,
        )
        built[body["name"]] = b
        for joint in body["joints"]:
            if joint["type"] == "free":
                b.add_freejoint(name=joint["name"])
                continue
            motor = joint.get("actuator", {})
            b.add_joint(
                name=joint["name"],
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=joint["axis"],
                pos=joint["pos"],
                range=joint["range"],
                limited=bool(joint.get("limited", True)),
                frictionloss=joint.get("frictionloss", 0.0),
                damping=joint.get("damping", 0.0),
                armature=motor.get("armature", 0.0),
            )
            if motor:
                actuated[joint["name"]] = (motor, joint["range"])
        for geom in body.get("collision_geoms", []):
            if geom["type"] not in _GEOM_TYPES:
                raise ConfigError(f"G1 facts: geom {geom['name']!r} has unsupported type {geom['type']!r}.")
            b.add_geom(
                name=geom["name"],
                type=_GEOM_TYPES[geom["type"]],
                size=geom["size"],
                pos=geom["pos"],
                quat=geom["quat"],
                friction=geom["friction"],
                contype=ROBOT_CONTYPE,
                conaffinity=ROBOT_CONAFFINITY,
                condim=3,
                rgba=[0.7, 0.7, 0.75, 1.0],
            )
        for site in body.get("sites", []):
            b.add_site(name=site["name"], pos=site["pos"], quat=site["quat"], size=[0.01, 0, 0])
    for name in facts["joint_order"]:
        if name not in actuated:
            raise ConfigError(f"G1 facts: joint {name!r} of the joint order has no actuator facts.")
        motor, rng = actuated[name]
        kp, kd, effort = motor["stiffness"], motor["damping"], motor["effort_limit"]
        add_pd_actuator(spec, joint=name, kp=kp, kd=kd, ctrlrange=rng, force=effort)
    return built[facts["bodies"][0]["name"]]


def home_qpos(model: mujoco.MjModel) -> np.ndarray:
    """(nq,) the home keyframe of the table for ``model`` (other joints, e.g. props', at qpos0)."""
    facts = g1_facts()
    qpos = model.qpos0.copy()
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    qpos[root : root + 3] = facts["home_keyframe"]["root_pos"]
    qpos[root + 3 : root + 7] = [1.0, 0.0, 0.0, 0.0]
    for name, value in facts["home_keyframe"]["joint_pos"].items():
        qpos[model.jnt_qposadr[model.joint(name).id]] = value
    return qpos


def home_ctrl(model: mujoco.MjModel) -> np.ndarray:
    """(nu,) PD targets holding the home pose, in actuator (joint-order) order."""
    qpos = home_qpos(model)
    return np.array([qpos[model.jnt_qposadr[model.actuator_trnid[i, 0]]] for i in range(model.nu)])


KNEES_BENT = {
    "left_hip_pitch_joint": -0.312,
    "right_hip_pitch_joint": -0.312,
    "left_knee_joint": 0.669,
    "right_knee_joint": 0.669,
    "left_ankle_pitch_joint": -0.363,
    "right_ankle_pitch_joint": -0.363,
    "left_elbow_joint": 0.6,
    "right_elbow_joint": 0.6,
    "left_shoulder_roll_joint": 0.2,
    "right_shoulder_roll_joint": -0.2,
    "left_shoulder_pitch_joint": 0.2,
    "right_shoulder_pitch_joint": 0.2,
}
"""mjlab's knees-bent G1 pose (joints not listed at 0): the offset tracking actions are taken around."""
ACTION_SCALE_FACTOR = 0.25
"""mjlab's per-joint action scale is this times the joint's effort limit over its stiffness."""


def _actuator_facts() -> dict[str, dict]:
    return {j["name"]: j["actuator"] for b in g1_facts()["bodies"] for j in b.get("joints", []) if "actuator" in j}


def action_scale(joints: list[str] | None = None) -> tuple[float, ...]:
    """Per-joint action scale (rad per unit action) in ``joints`` order (default: the joint order):
    0.25 x effort limit / stiffness, as mjlab scales G1 actions, so a unit action asks for a quarter of
    the joint's torque limit (hip pitch 0.548, knee 0.351, ankles 0.439, wrist pitch 0.075)."""
    facts = _actuator_facts()
    return tuple(
        ACTION_SCALE_FACTOR * facts[j]["effort_limit"] / facts[j]["stiffness"] for j in joints or joint_order()
    )


def knees_bent_ctrl() -> np.ndarray:
    """(29,) the knees-bent pose's joint targets in the joint order."""
    return np.array([KNEES_BENT.get(j, 0.0) for j in joint_order()])


def g1_spec(*, timestep: float = TIMESTEP, floor: bool = True) -> mujoco.MjSpec:
    """A scene with the G1 (and a floor), its ``home`` keyframe added."""
    from contactmimic.sim.spec import scene_spec

    spec = scene_spec(timestep=timestep, name="g1", floor=floor)
    add_g1(spec)
    model = spec.compile()
    spec.add_key(name="home", qpos=home_qpos(model).tolist(), ctrl=home_ctrl(model).tolist())
    return spec
