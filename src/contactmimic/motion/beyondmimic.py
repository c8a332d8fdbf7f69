"""Import a BeyondMimic / mjlab ``.npz``; every layout below is detected from shapes and names:

- ``joint_pos`` (T, J) in ``joint_names`` order (or the robot's, without names), or (T, 7 + J) with
  the floating base first (root xyz, root quaternion wxyz), with or without ``joint_names``;
  ``joint_vel`` (T, J) or (T, 6 + J) alike; ``fps``;
- ``body_pos_w`` / ``body_quat_w`` (wxyz) / ``body_lin_vel_w`` / ``body_ang_vel_w`` (T, B, .) in
  ``body_names`` order: the root pose is the robot's root body (``pelvis``) found by name, never
  body 0 (several tools write a ``world`` body first, all zeros); bodies the robot lacks (``world``,
  objects) are dropped and reported;
- ``object_pos_w`` (T, K, 3) or, for one object, (T, 3), ``object_quat_w`` (T, K, 4) or (T, 4);
  objects named by ``object_names``, else by the file's extra ``<name>_link`` bodies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import ImportReport, Robot, clip_from_joints

NON_BODIES = ("world",)
"""Bodies some retargeting tools write that belong to no robot and no object (dropped, reported)."""


def _object_names(arrays: dict, file_bodies: list[str] | None, robot: Robot, count: int) -> tuple[str, ...]:
    """Objects' names from where the file says: ``object_names``, else its extra ``<name>_link``
    bodies (not the robot's, not ``world``), else ``object0``, ``object1``..."""
    if "object_names" in arrays:
        names = tuple(str(n) for n in np.asarray(arrays["object_names"]).reshape(-1))
        if len(names) != count:
            raise ConfigError(f"motion import: {len(names)} object_names for {count} objects in object_pos_w.")
        return names
    extra = [b for b in file_bodies or () if b not in robot.body_names and b not in NON_BODIES]
    if len(extra) == count:
        return tuple(b[: -len("_link")] if b.endswith("_link") else b for b in extra)
    return tuple(f"object{i}" for i in range(count))


def import_beyondmimic(path: str | Path, robot: Robot) -> tuple[MotionClip, ImportReport]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    with np.load(path, allow_pickle=False) as data:
        keys = set(data.files)
        need = {"joint_pos", "fps"}
        if not need <= keys:
            raise ConfigError(
                f"motion import: {path.name} lacks {sorted(need - keys)} (BeyondMimic .npz needs "
                "joint_pos and fps; body_* arrays are optional)."
            )
        arrays = {k: np.asarray(data[k]) for k in keys}
    fps = float(np.asarray(arrays["fps"]).reshape(-1)[0])
    joint_pos = arrays["joint_pos"].astype(float)
    if joint_pos.ndim != 2:
        raise ConfigError(f"motion import: joint_pos must be (T, J), got {joint_pos.shape}.")
    for key, value in arrays.items():
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            raise ConfigError(f"motion import: {key} has NaN or infinite values.")
    if not (np.isfinite(fps) and fps > 0):
        raise ConfigError(f"motion import: fps must be a positive number, got {fps}.")
    joint_vel = arrays["joint_vel"].astype(float) if "joint_vel" in arrays else None
    n_robot = len(robot.joint_names)
    report = ImportReport("beyondmimic-npz", len(joint_pos), fps, 0)
    names = [str(n) for n in arrays["joint_names"]] if "joint_names" in arrays else None
    root_pos = root_quat = None
    n_named = len(names) if names is not None else n_robot
    if joint_pos.ndim == 2 and joint_pos.shape[1] == 7 + n_named:  # the floating base first, then the joints
        root_pos, root_quat, joint_pos = joint_pos[:, :3], joint_pos[:, 3:7], joint_pos[:, 7:]
        report.derived.append("root pose from joint_pos[:, :7]")
        if joint_vel is not None and joint_vel.shape[1] == 6 + n_named:
            joint_vel = joint_vel[:, 6:]
    if names is None:
        if joint_pos.shape[1] != n_robot:
            raise ConfigError(
                f"motion import: joint_pos has {joint_pos.shape[1]} columns and no joint_names; the "
                f"robot has {n_robot} joints (or {7 + n_robot} with the root pose first)."
            )
        names = list(robot.joint_names)
    if len(names) != joint_pos.shape[1]:
        raise ConfigError(
            f"motion import: {len(names)} joint_names for {joint_pos.shape[1]} joint_pos columns "
            f"(or {len(names) + 7} with the floating base first)."
        )
    unknown = [n for n in names if n not in robot.joint_names]
    if unknown:
        raise ConfigError(
            f"motion import: joints {unknown[:5]} are not the robot's; it has {list(robot.joint_names)[:5]}..."
        )
    missing = [n for n in robot.joint_names if n not in names]
    if missing:
        raise ConfigError(f"motion import: the file lacks robot joints {missing[:5]}.")
    order = [names.index(n) for n in robot.joint_names]
    joint_pos = joint_pos[:, order]
    report.mapped_joints = len(order)
    file_bodies = None
    if "body_pos_w" in arrays:
        file_bodies = [str(n) for n in arrays["body_names"]] if "body_names" in arrays else list(robot.body_names)
        if len(file_bodies) != arrays["body_pos_w"].shape[1]:
            raise ConfigError(
                f"motion import: {len(file_bodies)} body names for {arrays['body_pos_w'].shape[1]} "
                "bodies in body_pos_w."
            )
    objects = {}
    if "object_pos_w" in arrays:
        opos = arrays["object_pos_w"].astype(float)
        opos = opos[:, None] if opos.ndim == 2 else opos  # one object as (T, 3)
        oquat = arrays.get("object_quat_w", np.tile([1.0, 0, 0, 0], (*opos.shape[:2], 1))).astype(float)
        oquat = oquat[:, None] if oquat.ndim == 2 else oquat
        objects = {
            "object_names": _object_names(arrays, file_bodies, robot, opos.shape[1]),
            "object_pos_w": opos,
            "object_quat_w": oquat,
        }
    if file_bodies is not None and root_pos is None:
        root = robot.body_names[0]  # by name, never by index: several tools write a ``world`` body first
        if root not in file_bodies:
            raise ConfigError(
                f"motion import: {path.name} has no root body {root!r} in body_names "
                f"{file_bodies[:6]}...; it is needed for the root pose."
            )
        r = file_bodies.index(root)
        root_pos, root_quat = arrays["body_pos_w"][:, r].astype(float), arrays["body_quat_w"][:, r].astype(float)
        report.derived.append(f"root pose from body {root!r}")
    if root_pos is None:
        raise ConfigError("motion import: the file has neither a root pose in joint_pos nor body_pos_w.")
    clip = clip_from_joints(
        robot,
        fps=fps,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joint_pos,
        joint_names=robot.joint_names,
        source=f"beyondmimic-npz:{path.name}",
        objects=objects,
    )
    if file_bodies is not None:
        report.dropped_bodies = [n for n in file_bodies if n not in robot.body_names]
        keep = [file_bodies.index(n) for n in robot.body_names if n in file_bodies]
        if len(keep) == len(robot.body_names):  # the file's own poses and velocities, mapped by name
            sel = {
                k: arrays[k][:, keep].astype(float)
                for k in ("body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
                if k in arrays
            }
            clip = clip.with_(**sel).validate()
        else:
            report.derived.append("body poses by forward kinematics (the file lacks some robot bodies)")
    else:
        report.derived.append("body poses by forward kinematics")
    if joint_vel is not None and joint_vel.shape == (joint_pos.shape[0], len(order)):
        clip = clip.with_(joint_vel=joint_vel[:, order]).validate()
    return clip, report
