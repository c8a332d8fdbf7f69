"""HUMOTO sequences retargeted to the G1, object-aware, through the authoring solver.

HUMOTO (gated, non-commercial: it cannot ship) stores a sequence as ``<seq>/<seq>.pkl``: a dict with
``armature``, a list over frames (30 fps) of {bone name: [qw, qx, qy, qz, x, y, z]} in the world
frame (Z up, metres; Mixamo bone names such as ``mixamorig:Hips``), and ``objects``, {object name:
per-frame [qw, qx, qy, qz, x, y, z]}. Only plain data is unpickled (``gmr.load_data_pickle``).

Retargeting (``retarget``):

- **correspondence**: ``BONES`` maps Mixamo bones to G1 IK sites (joint centres, the pelvis, torso
  and head geoms); the pelvis also gets an orientation, its heading from the hip line and its pitch
  from the spine, so bone-orientation conventions never matter;
- **scale**: one factor, the G1's hip-to-ankle length over the performer's (first frame), applied to
  the whole scene: bones, object positions and the props' dimensions, so every contact of the
  performer with an object is a contact of the robot with the scaled object;
- **objects**: each HUMOTO object is given as a parametric prop (``PropCfg``: its kind and
  dimensions, e.g. from HUMOTO's mesh bounds); props that move become free props following their
  poses; the prop frame is the object's pose (its origin on the floor under its centre, as ours);
- **contacts and penetration**: a contact body touches a part in the frames where its bone lies
  within ``near`` of that part (scaled geometry); those windows steer the solver's collision
  avoidance (every other robot-part pair is kept apart), and the labels come from the geometry of
  the solved motion, as for every authored clip;
- **resampling**: the 30 fps bone positions are keys of linear tracks, the solver runs at 50 fps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.assets.g1.robot import home_qpos
from contactmimic.assets.props import PropCfg
from contactmimic.errors import ConfigError, check
from contactmimic.motion.authoring import author, ik_model
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.gmr import load_data_pickle
from contactmimic.motion.keyframes import ContactWindow, Key, MotionSpec, PlacedProp, Track

FPS_IN = 30.0
PREFIX = "mixamorig:"
BONES: dict[str, tuple[str, str | None, float]] = {
    "Hips": ("pelvis", "pelvis", 4.0),
    "Spine2": ("torso", "torso", 1.0),
    "Head": ("head", None, 0.5),
    **{
        f"{side.title()}{bone}": (f"{side}_{site}", body and f"{side}_{body}", cost)
        for side in ("left", "right")
        for bone, site, body, cost in (
            ("UpLeg", "hip_pt", "hip", 2.0),
            ("Leg", "knee_pt", "knee", 2.0),
            ("Foot", "ankle_pt", "ankle", 4.0),
            ("Arm", "shoulder_pt", "shoulder", 1.0),
            ("ForeArm", "elbow_pt", None, 1.0),
            ("Hand", "wrist_pt", "wrist", 2.0),
        )
    },
}
"""Mixamo bone (without the ``mixamorig:`` prefix) -> (G1 IK site, contact body it stands for or
None, IK position cost)."""
SCALED_FIELDS = ("width", "depth", "height", "backrest_height", "board_height", "thickness")


def is_humoto(path: str | Path) -> bool:
    """Whether ``path`` is a HUMOTO sequence directory or its ``.pkl`` (a dict with an armature)."""
    path = Path(path)
    if path.is_dir():
        return (path / f"{path.name}.pkl").is_file()
    if path.suffix != ".pkl" or not path.is_file():
        return False
    try:
        return "armature" in load_data_pickle(path, "HUMOTO")
    except ConfigError:
        return False


def load_humoto(path: str | Path) -> dict:
    """The sequence dict of a HUMOTO ``.pkl`` (or of its sequence directory), checked."""
    path = Path(path)
    if path.is_dir():
        path = path / f"{path.name}.pkl"
    data = load_data_pickle(path, "HUMOTO")
    for key in ("armature", "objects"):
        if key not in data:
            raise ConfigError(
                f"motion import: {path.name} lacks {key!r}; a HUMOTO sequence has 'armature' (frames "
                f"of bone -> [qw, qx, qy, qz, x, y, z]) and 'objects' (it has {sorted(data)})."
            )
    frames = data["armature"]
    check(
        isinstance(frames, list) and len(frames) >= 2 and all(isinstance(f, dict) for f in frames),
        f"motion import: {path.name}: 'armature' must be a list of at least 2 frames of bone dicts.",
    )
    needed = [PREFIX + b for b in BONES]
    missing = [b for b in needed if b not in frames[0]]
    if missing:
        raise ConfigError(f"motion import: {path.name} lacks bones {missing}; retargeting needs {needed}.")
    return data


def _bone_positions(data: dict) -> dict[str, np.ndarray]:
    out = {}
    for bone in BONES:
        arr = np.asarray([f[PREFIX + bone] for f in data["armature"]], dtype=float)
        check(
            arr.ndim == 2 and arr.shape[1] == 7 and np.isfinite(arr).all(),
            f"motion import: bone {bone!r} must be finite [qw, qx, qy, qz, x, y, z] per frame.",
        )
        out[bone] = arr[:, 4:7]
    return out


def _object_poses(data: dict, name: str, frames: int) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(data["objects"][name], dtype=float)
    check(
        arr.shape == (frames, 7) and np.isfinite(arr).all(),
        f"motion import: object {name!r} must have one finite [qw, qx, qy, qz, x, y, z] per frame ({frames}).",
    )
    quat = arr[:, :4] / np.linalg.norm(arr[:, :4], axis=1, keepdims=True)
    return arr[:, 4:7], quat


def g1_leg_length() -> float:
    model = ik_model([])
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    mujoco.mj_kinematics(model, data)
    return float(np.linalg.norm(data.body("left_hip_pitch_link").xpos - data.body("left_ankle_pitch_link").xpos))


def scaled_prop(prop: PropCfg, scale: float) -> PropCfg:
    return dataclasses.replace(prop, **{f: getattr(prop, f) * scale for f in SCALED_FIELDS})


def _heading_quat(left: np.ndarray, right: np.ndarray, up_from: np.ndarray, up_to: np.ndarray) -> np.ndarray:
    """(T, 4) pelvis orientation: lateral axis along the hip line, pitch from the spine."""
    out = np.zeros((len(left), 4))
    for t in range(len(left)):
        y = left[t] - right[t]
        y[2] = 0.0
        y /= max(np.linalg.norm(y), 1e-9)
        z = up_to[t] - up_from[t]
        z -= y * (z @ y)
        z /= max(np.linalg.norm(z), 1e-9)
        x = np.cross(y, z)
        mujoco.mju_mat2Quat(out[t], np.column_stack([x, y, z]).flatten())
    return out


def _contact_windows(
    bones: dict[str, np.ndarray], props: Sequence[PropCfg], poses, near: float, times: np.ndarray
) -> list[ContactWindow]:
    """Windows where a contact body's bone lies within ``near`` of a part (boxes of the scaled props)."""
    from contactmimic.motion.authoring import _part_geoms

    model = ik_model(props)
    data = mujoco.MjData(model)
    parts = _part_geoms(model, props)
    mocap = [int(model.body_mocapid[model.body(p.body_name).id]) for p in props]
    inside = {}
    for t in range(len(times)):
        for k, (pos, quat) in enumerate(poses):
            data.mocap_pos[mocap[k]], data.mocap_quat[mocap[k]] = pos[t], quat[t]
        mujoco.mj_kinematics(model, data)
        for bone, (_, body, _) in BONES.items():
            if body is None:
                continue
            for part, geoms in parts.items():
                d = min(_box_distance(model, data, g, bones[bone][t]) for g in geoms)
                inside.setdefault((body, part), np.zeros(len(times), dtype=bool))[t] |= d < near
    windows = []
    for (body, part), mask in inside.items():
        edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if b - a >= 2:
                windows.append(ContactWindow(body, part, float(times[a]), float(times[b - 1]) + 1e-6))
    return windows


def _box_distance(model, data, geom: int, point: np.ndarray) -> float:
    rot = data.geom_xmat[geom].reshape(3, 3)
    local = np.abs(rot.T @ (point - data.geom_xpos[geom])) - model.geom_size[geom]
    return float(np.linalg.norm(np.maximum(local, 0.0)) + min(local.max(), 0.0))


def retarget(data: dict, props: Mapping[str, PropCfg], *, near: float = 0.12, name: str = "humoto") -> MotionSpec:
    """The authoring spec of a HUMOTO sequence (see the module docstring); ``props`` maps every
    HUMOTO object name to the prop that stands for it (its name is set to the object's)."""
    bones = _bone_positions(data)
    frames = len(data["armature"])
    unknown = sorted(set(data["objects"]) - set(props))
    if unknown:
        raise ConfigError(
            f"motion import: give a prop for every HUMOTO object; missing {unknown} "
            f"(objects: {sorted(data['objects'])})."
        )
    human_leg = float(np.linalg.norm(bones["LeftUpLeg"][0] - bones["LeftFoot"][0]))
    check(human_leg > 0.1, f"motion import: the performer's leg is {human_leg:.3f} m long; is the file in metres?")
    scale = g1_leg_length() / human_leg
    bones = {b: p * scale for b, p in bones.items()}
    times = np.arange(frames) / FPS_IN
    placed, poses, cfgs = [], [], []
    for obj in sorted(data["objects"]):
        pos, quat = _object_poses(data, obj, frames)
        pos = pos * scale
        cfg = scaled_prop(dataclasses.replace(props[obj], name=obj), scale)
        moving = float(np.ptp(pos, axis=0).max()) > 1e-3
        cfg = dataclasses.replace(cfg, free=cfg.free or moving)
        keys = (
            tuple(Key(float(t), tuple(pos[i]), tuple(quat[i]), ease=False) for i, t in enumerate(times))
            if moving
            else (Key(0.0, tuple(pos[0]), tuple(quat[0])),)
        )
        placed.append(PlacedProp(cfg, keys))
        poses.append((pos, quat))
        cfgs.append(cfg)
    pelvis_quat = _heading_quat(bones["LeftUpLeg"], bones["RightUpLeg"], bones["Hips"], bones["Spine2"])
    tracks = []
    for bone, (site, _, cost) in BONES.items():
        oriented = bone == "Hips"
        keys = tuple(
            Key(float(t), tuple(bones[bone][i]), tuple(pelvis_quat[i]) if oriented else None, ease=False)
            for i, t in enumerate(times)
        )
        tracks.append(Track(site, keys, position_cost=cost, orientation_cost=1.0 if oriented else 0.0))
    windows = _contact_windows(bones, cfgs, poses, near * scale, times)
    return MotionSpec(
        name,
        f"HUMOTO sequence retargeted to the G1 (scale {scale:.3f})",
        float(times[-1]),
        tuple(placed),
        tuple(tracks),
        contacts=tuple(windows),
        posture_cost=0.02,
    )


def import_humoto(path: str | Path, props: Mapping[str, PropCfg], *, near: float = 0.12) -> MotionClip:
    """A labelled G1 clip of a HUMOTO sequence."""
    data = load_humoto(path)
    spec = retarget(data, props, near=near, name=Path(path).stem)
    clip = author(spec)
    return clip.with_(
        source=f"HUMOTO sequence {Path(path).name}, retargeted by contactmimic",
        license="HUMOTO license (non-commercial research); see the dataset's terms",
    )
