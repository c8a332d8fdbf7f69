"""Importers of robot motion files into ``MotionClip``.

- BeyondMimic / mjlab ``.npz``: ``joint_pos`` (T, J) or (T, 7 + J) with the root pose first,
  ``joint_vel``, ``body_pos_w``, ``body_quat_w`` (wxyz), ``body_lin_vel_w``, ``body_ang_vel_w``,
  ``fps``; optional ``joint_names`` / ``body_names`` (else the robot's own order), optional
  ``object_pos_w`` / ``object_quat_w``. Bodies the robot lacks are dropped and reported.
- Unitree LAFAN-style G1 ``.csv``: no header; per row root xyz, root quaternion **xyzw**, then the
  joints in the robot's order; 30 fps, resampled to 50 fps (linear, slerp for the root).
- GMR ``.pkl`` (``motion/gmr.py``): ``fps``, ``root_pos``, ``root_rot`` (xyzw), ``dof_pos`` in the
  robot's order; resampled to 50 fps the same way.

Everything maps by name. Where a format lacks body poses or velocities, forward kinematics of the
robot model (``mj_kinematics`` per frame) fills them, and velocities are finite differences. The
robot model is passed in (``motion/`` sits below ``tasks/``): any MjModel with a free root joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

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
        bodies = [model.body(b).name for b in range(model.nbody) if b == root_body or
                  _is_descendant(model, b, root_body)]
        return cls(model=model, joint_names=tuple(names), body_names=tuple(bodies))


def _is_descendant(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


# -- quaternions (wxyz) ----------------------------------------------------------------------------

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions (..., 4) at fractions ``s`` (...,)."""
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[..., None] < 0, -q1, q1)
    dot = np.abs(dot).clip(-1.0, 1.0)
    theta = np.arccos(dot)
    small = theta < 1e-6
    sin = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1 - s, np.sin((1 - s) * theta) / sin)
    w1 = np.where(small, s, np.sin(s * theta) / sin)
    out = w0[..., None] * q0 + w1[..., None] * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def angular_velocity(quat: np.ndarray, fps: float) -> np.ndarray:
    """World-frame angular velocity (T, ..., 3) of a quaternion trajectory (T, ..., 4), forward
    differences (the last frame repeats the one before)."""
    dq = _qmul(quat[1:], _qconj(quat[:-1]))
    dq = np.where(dq[..., :1] < 0, -dq, dq)
    vec = dq[..., 1:]
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(norm, dq[..., :1])
    omega = np.where(norm > 1e-12, vec / np.maximum(norm, 1e-12) * angle, 2 * vec) * fps
    return np.concatenate([omega, omega[-1:]], axis=0)


def _velocity(x: np.ndarray, fps: float) -> np.ndarray:
    return np.gradient(x, 1.0 / fps, axis=0)


# -- forward kinematics ----------------------------------------------------------------------------

def forward_kinematics(robot: Robot, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray,
                       joint_names) -> tuple[np.ndarray, np.ndarray]:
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
        data.qpos[root_adr:root_adr + 3] = root_pos[i]
        data.qpos[root_adr + 3:root_adr + 7] = root_quat[i]
        data.qpos[adr] = joint_pos[i]
        mujoco.mj_kinematics(model, data)
        pos[i], quat[i] = data.xpos[bodies], data.xquat[bodies]
    return pos, quat


def clip_from_joints(robot: Robot, *, fps: float, root_pos: np.ndarray, root_quat: np.ndarray,
                     joint_pos: np.ndarray, joint_names, source: str, license: str = "",
                     objects: dict | None = None) -> MotionClip:
    """A full clip from root and joint trajectories: body poses by FK, velocities by differences."""
    body_pos, body_quat = forward_kinematics(robot, root_pos, root_quat, joint_pos, joint_names)
    objects = objects or {}
    return MotionClip(
        fps=fps, joint_names=tuple(joint_names), body_names=robot.body_names, root_pos=root_pos, root_quat=root_quat,
        joint_pos=joint_pos, joint_vel=_velocity(joint_pos, fps), body_pos_w=body_pos, body_quat_w=body_quat,
        body_lin_vel_w=_velocity(body_pos, fps), body_ang_vel_w=angular_velocity(body_quat, fps),
        source=source, license=license, **objects).validate(joint_names=robot.joint_names,
                                                            body_names=robot.body_names)


# -- formats ---------------------------------------------------------------------------------------

def import_beyondmimic(path: str | Path, robot: Robot) -> tuple[MotionClip, ImportReport]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    with np.load(path, allow_pickle=False) as data:
        keys = set(data.files)
        need = {"joint_pos", "fps"}
        if not need <= keys:
            raise ConfigError(f"motion import: {path.name} lacks {sorted(need - keys)} (BeyondMimic .npz needs "
                              "joint_pos and fps; body_* arrays are optional).")
        arrays = {k: np.asarray(data[k]) for k in keys}
    fps = float(np.asarray(arrays["fps"]).reshape(-1)[0])
    joint_pos = arrays["joint_pos"].astype(float)
    n_robot = len(robot.joint_names)
    report = ImportReport("beyondmimic-npz", len(joint_pos), fps, 0)
    names = [str(n) for n in arrays["joint_names"]] if "joint_names" in arrays else None
    root_pos = root_quat = None
    if names is None and joint_pos.shape[1] == 7 + n_robot:
        root_pos, root_quat, joint_pos = joint_pos[:, :3], joint_pos[:, 3:7], joint_pos[:, 7:]
        report.derived.append("root pose from joint_pos[:, :7]")
    if names is None:
        if joint_pos.shape[1] != n_robot:
            raise ConfigError(f"motion import: joint_pos has {joint_pos.shape[1]} columns and no joint_names; the "
                              f"robot has {n_robot} joints (or {7 + n_robot} with the root pose first).")
        names = list(robot.joint_names)
    if len(names) != joint_pos.shape[1]:
        raise ConfigError(f"motion import: {len(names)} joint_names for {joint_pos.shape[1]} joint_pos columns.")
    unknown = [n for n in names if n not in robot.joint_names]
    if unknown:
        raise ConfigError(f"motion import: joints {unknown[:5]} are not the robot's; it has "
                          f"{list(robot.joint_names)[:5]}...")
    missing = [n for n in robot.joint_names if n not in names]
    if missing:
        raise ConfigError(f"motion import: the file lacks robot joints {missing[:5]}.")
    order = [names.index(n) for n in robot.joint_names]
    joint_pos = joint_pos[:, order]
    report.mapped_joints = len(order)
    objects = {}
    if "object_pos_w" in arrays:
        opos = arrays["object_pos_w"].astype(float)
        opos = opos[:, None] if opos.ndim == 2 else opos
        oquat = arrays.get("object_quat_w", np.tile([1.0, 0, 0, 0], (*opos.shape[:2], 1))).astype(float)
        oquat = oquat[:, None] if oquat.ndim == 2 else oquat
        objects = {"object_names": tuple(f"object{i}" for i in range(opos.shape[1])), "object_pos_w": opos,
                   "object_quat_w": oquat}
    if "body_pos_w" in arrays and root_pos is None:
        root_pos, root_quat = arrays["body_pos_w"][:, 0].astype(float), arrays["body_quat_w"][:, 0].astype(float)
        report.derived.append("root pose from the first body")
    if root_pos is None:
        raise ConfigError("motion import: the file has neither a root pose in joint_pos nor body_pos_w.")
    clip = clip_from_joints(robot, fps=fps, root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos,
                            joint_names=robot.joint_names, source=f"beyondmimic-npz:{path.name}", objects=objects)
    if "body_pos_w" in arrays:
        file_bodies = [str(n) for n in arrays["body_names"]] if "body_names" in arrays else list(robot.body_names)
        if len(file_bodies) != arrays["body_pos_w"].shape[1]:
            raise ConfigError(f"motion import: {len(file_bodies)} body names for {arrays['body_pos_w'].shape[1]} "
                              "bodies in body_pos_w.")
        report.dropped_bodies = [n for n in file_bodies if n not in robot.body_names]
        keep = [file_bodies.index(n) for n in robot.body_names if n in file_bodies]
        if len(keep) == len(robot.body_names):  # the file's own poses and velocities, mapped by name
            sel = {k: arrays[k][:, keep].astype(float) for k in ("body_pos_w", "body_quat_w", "body_lin_vel_w",
                                                                   "body_ang_vel_w") if k in arrays}
            clip = clip.with_(**sel).validate()
        else:
            report.derived.append("body poses by forward kinematics (the file lacks some robot bodies)")
    else:
        report.derived.append("body poses by forward kinematics")
    if "joint_vel" in arrays and arrays["joint_vel"].shape == (arrays["joint_pos"].shape[0], len(order)):
        clip = clip.with_(joint_vel=arrays["joint_vel"][:, order].astype(float)).validate()
    return clip, report


def import_lafan_csv(path: str | Path, robot: Robot, *, fps_in: float = 30.0, fps_out: float = 50.0
                     ) -> tuple[MotionClip, ImportReport]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    try:
        rows = np.loadtxt(path, delimiter=",", ndmin=2)
    except ValueError as err:
        raise ConfigError(f"motion import: {path.name} is not a numeric CSV (LAFAN-style G1 CSV has no header): "
                          f"{err}") from err
    n = len(robot.joint_names)
    if rows.shape[1] != 7 + n:
        raise ConfigError(f"motion import: {path.name} has {rows.shape[1]} columns; a G1 CSV has 7 + {n} "
                          "(root xyz, root quaternion xyzw, joints).")
    if not np.isfinite(rows).all():
        raise ConfigError(f"motion import: {path.name} has non-finite values.")
    root_pos, quat_xyzw, joints = rows[:, :3], rows[:, 3:7], rows[:, 7:]
    root_quat = quat_xyzw[:, [3, 0, 1, 2]]
    norms = np.linalg.norm(root_quat, axis=1)
    if np.abs(norms - 1).max() > 1e-3:
        raise ConfigError(f"motion import: {path.name} root quaternions are not unit (norms {norms.min():.3f}.."
                          f"{norms.max():.3f}).")
    clip = resampled_clip(robot, root_pos, root_quat, joints, fps_in=fps_in, fps_out=fps_out,
                          source=f"lafan-csv:{path.name}")
    return clip, ImportReport("lafan-csv", clip.num_frames, fps_out, n,
                              derived=[f"resampled {fps_in:g} -> {fps_out:g} fps (slerp for the root)",
                                       "body poses by forward kinematics", "velocities by finite differences"])


def resampled_clip(robot: Robot, root_pos: np.ndarray, root_quat: np.ndarray, joints: np.ndarray, *, fps_in: float,
                   fps_out: float, source: str) -> MotionClip:
    """A clip at ``fps_out`` from root poses (wxyz) and joints (the robot's order) at ``fps_in``:
    linear interpolation, slerp for the root orientation, then forward kinematics."""
    t_in = np.arange(len(root_pos)) / fps_in
    t_out = np.arange(0.0, t_in[-1] + 1e-9, 1.0 / fps_out)
    idx = np.clip(np.searchsorted(t_in, t_out, side="right") - 1, 0, len(root_pos) - 2)
    s = (t_out - t_in[idx]) * fps_in
    lerp = lambda x: x[idx] + (x[idx + 1] - x[idx]) * s[:, None]  # noqa: E731
    return clip_from_joints(robot, fps=fps_out, root_pos=lerp(root_pos),
                            root_quat=slerp(root_quat[idx], root_quat[idx + 1], s), joint_pos=lerp(joints),
                            joint_names=robot.joint_names, source=source)


def import_motion(path: str | Path, robot: Robot) -> tuple[MotionClip, ImportReport]:
    """Import by file type: ``.npz`` (BeyondMimic/mjlab, or an already converted clip), ``.csv`` (LAFAN),
    ``.pkl`` (GMR)."""
    path = Path(path)
    if path.suffix in (".csv", ".npz", ".pkl") and not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    if path.suffix == ".csv":
        return import_lafan_csv(path, robot)
    if path.suffix == ".pkl":
        from contactmimic.motion.gmr import import_gmr_pkl

        return import_gmr_pkl(path, robot)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            is_clip = "meta" in data.files
        if is_clip:
            clip = MotionClip.load(path).validate(joint_names=robot.joint_names)
            return clip, ImportReport("contactmimic-clip", clip.num_frames, clip.fps, len(clip.joint_names))
        return import_beyondmimic(path, robot)
    raise ConfigError(f"motion import: unsupported file type {path.suffix!r}; supported: .npz (BeyondMimic/mjlab), "
                      ".csv (LAFAN-style G1), .pkl (GMR).")
