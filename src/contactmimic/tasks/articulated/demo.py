"""Reference grasps and pure-geometry opening demos of the hand on an articulated object.

The grasp is found by simulation, not by hand-tuned angles, so it fits any handle: the hand is
placed with open fingers just outside the bar (``scene.nominal_grasp``), the part's joint is held
by a very large damping, and the fingers close toward ``CLOSE_TARGETS`` until the bar stops them.
The settled state is the reference grasp; its PD targets are the settled finger angles plus
``SQUEEZE`` radians, so the grip presses on the bar at every reset.

The demo is kinematic: the part opens along a minimum-jerk profile by the object's scripted
amount while the wrist keeps the grasp's pose relative to the handle (solved in closed form by
``hand.wrist_qpos_from_pose``), the fingers keep their grasp targets. No IK library is needed for
that: the wrist chain's inverse is exact. Replaying the demo's hand targets through the PD
controllers, with the part free and only contact to move it, must open the part; a test checks it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.assets.articulated.objects import ObjectInfo
from contactmimic.assets.smplx_hand import HandCfg
from contactmimic.atomic import replacing, write_json
from contactmimic.errors import check
from contactmimic.tasks.articulated.scene import (
    OBJECT_PREFIX,
    Mount,
    articulated_spec,
    mount_for,
    nominal_grasp,
    object_frames,
)

CLOSE_TARGETS: dict[str, float] = {
    **{
        f"{hand_mod.SIDE}_{f}{i}_flex": v
        for f in ("index", "middle", "ring", "pinky")
        for i, v in ((1, 0.7), (2, 1.75), (3, 1.4))
    },
    f"{hand_mod.SIDE}_thumb1_abd": 0.4,
    f"{hand_mod.SIDE}_thumb1_flex": 0.7,
    f"{hand_mod.SIDE}_thumb2_flex": 0.9,
    f"{hand_mod.SIDE}_thumb3_flex": 0.9,
}
"""Finger targets the closing drives toward (radians); the bar stops the fingers before them."""
SQUEEZE = 0.3
"""Radians the grasp's finger targets lie beyond the settled angles (grip = finger_kp x this)."""
CLOSE_SECONDS, SETTLE_SECONDS = 0.4, 0.6
DEMO_SECONDS, HOLD_SECONDS = 3.0, 0.5
CONTROL_DT = 0.02


@dataclass(frozen=True)
class Grasp:
    """The reference grasp of the hand on one object."""

    mount: Mount
    qpos: np.ndarray
    """(nq,) scene qpos at the grasp (hand 51, then the part joint at 0)."""
    ctrl: np.ndarray
    """(51,) PD targets that hold it."""
    wrist_in_handle: tuple[np.ndarray, np.ndarray]
    """The wrist's (position, rotation) in the handle site's frame at the grasp."""


@dataclass(frozen=True)
class DemoTrajectory:
    """A pure-geometry opening: per control frame, hand targets and where the part and handle are."""

    object_name: str
    dt: float
    hand_qpos: np.ndarray
    """(T, 51) hand joint targets: wrist from the handle's pose, fingers at the grasp targets."""
    part_q: np.ndarray
    """(T,) the part joint's scripted value."""
    handle_pos: np.ndarray
    """(T, 3) world position of the handle site."""
    handle_quat: np.ndarray
    """(T, 4) world wxyz orientation of the handle site."""
    opening: float
    """The scripted opening (m or rad)."""

    def save(self, path: str | Path) -> None:
        """Write the trajectory as one ``.npz`` (atomically: a temporary file, then a rename)."""
        with replacing(path) as tmp, open(tmp, "wb") as f:
            np.savez(
                f,
                hand_qpos=self.hand_qpos,
                part_q=self.part_q,
                handle_pos=self.handle_pos,
                handle_quat=self.handle_quat,
                meta=json.dumps(
                    {
                        "object": self.object_name,
                        "dt": self.dt,
                        "opening": self.opening,
                        "joints": list(hand_mod.JOINT_NAMES),
                    }
                ),
            )

    @classmethod
    def load(cls, path: str | Path) -> DemoTrajectory:
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            return cls(
                object_name=meta["object"],
                dt=meta["dt"],
                hand_qpos=data["hand_qpos"],
                part_q=data["part_q"],
                handle_pos=data["handle_pos"],
                handle_quat=data["handle_quat"],
                opening=meta["opening"],
            )


def _dof_ids(model: mujoco.MjModel, joints) -> np.ndarray:
    return np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in joints])


def initial_mount(object_spec: mujoco.MjSpec, info: ObjectInfo, hand: HandCfg) -> tuple[Mount, np.ndarray]:
    """The mount and the (6,) wrist joint values that put the hand at the nominal grasp."""
    site_pos, site_rot, axis = object_frames(object_spec, info)
    pos, rot = nominal_grasp(hand, info, site_pos, site_rot)
    mount = mount_for(rot, pos, axis, info.prismatic)
    return mount, hand_mod.wrist_qpos_from_pose(np.zeros(3), mount.rot.T @ rot)


def compute_grasp(object_spec: mujoco.MjSpec, info: ObjectInfo, hand: HandCfg | None = None) -> Grasp:
    """Close the fingers on the handle with the part held still; return the settled grasp."""
    hand = hand or HandCfg()
    mount, wrist0 = initial_mount(object_spec, info, hand)
    model = articulated_spec(object_spec, info, mount, hand).compile()
    data = mujoco.MjData(model)
    hand_adr = _dof_ids(model, hand_mod.JOINT_NAMES)
    data.qpos[hand_adr[:6]] = wrist0
    part_dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, OBJECT_PREFIX + info.joint)]
    model.dof_damping[part_dof] = 1e6  # hold the part while the fingers close
    act = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i): i for i in range(model.nu)}
    target = np.zeros(model.nu)
    for joint, value in CLOSE_TARGETS.items():
        target[act[joint]] = value
    dt = model.opt.timestep
    close_steps, settle_steps = int(CLOSE_SECONDS / dt), int(SETTLE_SECONDS / dt)
    for step in range(close_steps + settle_steps):
        data.ctrl[:] = target * min(1.0, (step + 1) / close_steps)
        data.ctrl[:6] = wrist0
        mujoco.mj_step(model, data)
    check(bool(np.isfinite(data.qpos).all()), f"grasp on {info.name!r}: the simulation diverged.")
    settled = data.qpos[hand_adr]
    finger = np.array([j in CLOSE_TARGETS for j in hand_mod.JOINT_NAMES])
    ctrl = np.where(finger, np.minimum(settled + SQUEEZE, target), 0.0)
    ctrl[:6] = wrist0
    ctrl = np.clip(ctrl, model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
    qpos = data.qpos.copy()
    qpos[hand_adr[:6]] = wrist0  # the wrist's PD target; start exactly there
    qpos[hand_adr[6:]] = settled[6:]
    site_pos, site_rot, _ = object_frames(object_spec, info)
    wrist_rot = mount.rot @ _wrist_rotation(wrist0)
    wrist_in_handle = (site_rot.T @ (mount.pos - site_pos), site_rot.T @ wrist_rot)
    return Grasp(mount=mount, qpos=qpos, ctrl=ctrl, wrist_in_handle=wrist_in_handle)


def _wrist_rotation(wrist_q: np.ndarray) -> np.ndarray:
    """Rotation of the wrist chain (intrinsic z-y-x) in the mount frame."""
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    for angle, axis in zip(wrist_q[3:], ((0, 0, 1), (0, 1, 0), (1, 0, 0)), strict=True):
        step = np.zeros(4)
        mujoco.mju_axisAngle2Quat(step, np.array(axis, dtype=float), float(angle))
        mujoco.mju_mulQuat(quat, quat.copy(), step)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    return rot.reshape(3, 3)


def min_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def demo_trajectory(
    object_spec: mujoco.MjSpec,
    info: ObjectInfo,
    grasp: Grasp,
    *,
    opening: float | None = None,
    seconds: float = DEMO_SECONDS,
    hold_seconds: float = HOLD_SECONDS,
    dt: float = CONTROL_DT,
) -> DemoTrajectory:
    """The hand following the handle while the part opens by ``opening`` (default: the object's)."""
    opening = info.demo_opening if opening is None else opening
    check(
        info.range[0] <= opening <= info.range[1],
        f"demo opening {opening} is outside the joint range {info.range} of {info.name!r}.",
    )
    frames = round((seconds + hold_seconds) / dt) + 1
    part_q = opening * min_jerk(np.arange(frames) * dt / seconds)
    model = object_spec.copy().compile()
    data = mujoco.MjData(model)
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, info.joint)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, info.handle_site)
    hand_qpos = np.zeros((frames, len(hand_mod.JOINT_NAMES)))
    handle_pos, handle_quat = np.zeros((frames, 3)), np.zeros((frames, 4))
    rel_pos, rel_rot = grasp.wrist_in_handle
    mount = grasp.mount
    for t, q in enumerate(part_q):
        data.qpos[model.jnt_qposadr[jid]] = q
        mujoco.mj_kinematics(model, data)
        site_pos, site_rot = data.site_xpos[sid], data.site_xmat[sid].reshape(3, 3)
        wrist_pos, wrist_rot = site_pos + site_rot @ rel_pos, site_rot @ rel_rot
        hand_qpos[t, :6] = hand_mod.wrist_qpos_from_pose(mount.rot.T @ (wrist_pos - mount.pos), mount.rot.T @ wrist_rot)
        hand_qpos[t, 6:] = grasp.ctrl[6:]
        handle_pos[t] = site_pos
        mujoco.mju_mat2Quat(handle_quat[t], data.site_xmat[sid])
    return DemoTrajectory(
        object_name=info.name,
        dt=dt,
        hand_qpos=hand_qpos,
        part_q=part_q,
        handle_pos=handle_pos,
        handle_quat=handle_quat,
        opening=opening,
    )


_CACHE: dict[tuple[str, HandCfg], tuple[Grasp, DemoTrajectory]] = {}


def grasp_and_demo(key: str, builder, hand: HandCfg | None = None) -> tuple[Grasp, DemoTrajectory]:
    """The grasp and demo of the object built by ``builder() -> (spec, info)``, cached per process
    by (``key``, hand config): every env, baseline and render of one object shares one grasp."""
    hand = hand or HandCfg()
    if (key, hand) not in _CACHE:
        spec, info = builder()
        grasp = compute_grasp(spec, info, hand)
        _CACHE[(key, hand)] = (grasp, demo_trajectory(spec, info, grasp))
    return _CACHE[(key, hand)]


def export_demos(objects: list[str], out: str | Path) -> dict:
    """Write each object's demo as ``<name>.npz`` and an ``index.json`` listing them (atomically
    per file); returns the index."""
    from contactmimic.assets.articulated.library import resolve_object

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    index = {
        "format": "contactmimic-demos",
        "version": 1,
        "dt": CONTROL_DT,
        "joints": list(hand_mod.JOINT_NAMES),
        "demos": [],
    }
    for name in objects:
        key, spec, info = resolve_object(name)
        _, demo = grasp_and_demo(key, lambda spec=spec, info=info: (spec, info))
        file = f"{info.name}.npz"
        demo.save(out / file)
        index["demos"].append(
            {
                "object": name,
                "file": file,
                "frames": len(demo.part_q),
                "opening": demo.opening,
                "prismatic": info.prismatic,
            }
        )
    write_json(index, out / "index.json", indent=2)
    return index
