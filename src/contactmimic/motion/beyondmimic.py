"""Import a BeyondMimic / mjlab ``.npz``: ``joint_pos`` (T, J) or (T, 7 + J) with the root pose
first, ``joint_vel``, ``body_pos_w``, ``body_quat_w`` (wxyz), ``body_lin_vel_w``,
``body_ang_vel_w``, ``fps``; optional ``joint_names`` / ``body_names`` (else the robot's own
order), optional ``object_pos_w`` / ``object_quat_w``. Bodies the robot lacks are dropped and
reported; everything maps by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import ImportReport, Robot, clip_from_joints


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
