"""The CONTACTMimic scene of a motion clip: the G1 plus the clip's props, and contact labels for a
clip from its geometry.

A clip describes its props in ``object_geometry`` (the ``PropCfg`` fields per object name), so any
clip file rebuilds its own scene: each prop is placed at its pose in the clip's first frame (a
free prop, such as a box to lift, gets a free joint and follows the clip at resets). Contact
parts are the props' parts, named ``<part>`` with one prop and ``<prop>/<part>`` with several.
``label_clip`` derives the labels and contact points of a clip that has props (``motion import
--prop``, and the built-in clips).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from contactmimic.assets.g1.bodies import CONTACT_BODIES, CONTACT_FRAME_LINKS
from contactmimic.assets.g1.robot import ROOT_JOINT, add_g1
from contactmimic.assets.props import PropCfg, add_prop, free_joint_name, part_geoms, part_name
from contactmimic.contact.spec import ContactSpec, add_contact_sensors
from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.labels import LabelCfg, contact_geometry, derive_labels
from contactmimic.sim.spec import scene_spec

DISTANCE_PARTS = ("seat", "top", "board", "box")
"""Parts whose distance to every contact body is sensed (for the contact-distance penalty): the
surfaces a body is meant to approach. Legs and frames are left out: distance sensors cost physics."""


def clip_props(clip: MotionClip) -> list[PropCfg]:
    """The clip's props from its ``object_geometry`` (in object order)."""
    props = []
    for name in clip.object_names:
        params = clip.object_geometry.get(name)
        if params is None:
            raise ConfigError(
                f"motion clip object {name!r} has no geometry (object_geometry); import the clip with "
                "`contactmimic motion import --prop ...` to describe it."
            )
        valid = {f.name for f in dataclasses.fields(PropCfg)}
        unknown = sorted(set(params) - valid)
        if unknown:
            raise ConfigError(f"object_geometry of {name!r} has unknown fields {unknown}; PropCfg has {sorted(valid)}.")
        props.append(PropCfg(**(params | {"name": name})))
    return props


def scene_parts(props: Sequence[PropCfg]) -> dict[str, tuple[str, ...]]:
    """Part name -> geoms over all props (``<prop>/<part>`` when there are several props)."""
    parts: dict[str, tuple[str, ...]] = {}
    for prop in props:
        for part, geoms in part_geoms(prop).items():
            parts[part_name(prop.body_name, part, num_props=len(props))] = geoms
    return parts


def tracking_scene_spec(
    props: Sequence[PropCfg], poses: Sequence[tuple[np.ndarray, np.ndarray]] = ()
) -> tuple[mujoco.MjSpec, ContactSpec | None]:
    """The G1 and ``props`` (each at its (pos, wxyz quat) in ``poses``, default the origin), with the
    contact sensors of the 12 contact bodies x the props' parts (no contact spec without props)."""
    spec = scene_spec(timestep=0.005, name="g1_" + "_".join(p.body_name for p in props) if props else "g1")
    add_g1(spec)
    for i, prop in enumerate(props):
        pos, quat = poses[i] if i < len(poses) else (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        add_prop(spec, prop, pos=list(map(float, pos)), quat=list(map(float, quat)))
    if not props:
        return spec, None
    parts = scene_parts(props)
    near = [name for name in parts if name.split("/")[-1] in DISTANCE_PARTS]
    contact = ContactSpec(bodies=dict(CONTACT_BODIES), parts=parts, distance_parts=tuple(near))
    add_contact_sensors(spec, contact)
    return spec, contact


def clip_qpos(model: mujoco.MjModel, clip: MotionClip, props: Sequence[PropCfg]) -> np.ndarray:
    """(T, nq) full model states of the clip: robot root and joints, free props at their poses."""
    qpos = np.tile(model.qpos0, (clip.num_frames, 1))
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    qpos[:, root : root + 3], qpos[:, root + 3 : root + 7] = clip.root_pos, clip.root_quat
    for j, name in enumerate(clip.joint_names):
        qpos[:, model.jnt_qposadr[model.joint(name).id]] = clip.joint_pos[:, j]
    for o, prop in enumerate(props):
        if prop.free:
            adr = model.jnt_qposadr[model.joint(free_joint_name(prop.body_name)).id]
            qpos[:, adr : adr + 3], qpos[:, adr + 3 : adr + 7] = clip.object_pos_w[:, o], clip.object_quat_w[:, o]
    return qpos


def label_clip(
    clip: MotionClip,
    props: Sequence[PropCfg],
    placements: Mapping[str, Sequence[float]] | None = None,
    cfg: LabelCfg | None = None,
) -> MotionClip:
    """``clip`` with ``props`` as its objects and contact labels and points derived from the geometry.

    A prop the clip already has (same name) follows the clip's poses; any other needs a fixed
    placement ``placements[name] = (x, y, z)`` (or (x, y, z, qw, qx, qy, qz)) and keeps it all clip long.
    """
    placements = dict(placements or {})
    t = clip.num_frames
    pos, quat = [], []
    for prop in props:
        name = prop.body_name
        if name in clip.object_names:
            o = clip.object_names.index(name)
            pos.append(clip.object_pos_w[:, o]), quat.append(clip.object_quat_w[:, o])
            continue
        place = placements.get(name)
        if place is None or len(place) not in (3, 7):
            raise ConfigError(
                f"prop {name!r} is not among the clip's objects {list(clip.object_names)}; give its "
                "placement as x,y,z (or x,y,z,qw,qx,qy,qz)."
            )
        place = np.asarray(place, dtype=float)
        q = place[3:] / np.linalg.norm(place[3:]) if len(place) == 7 else np.array([1.0, 0.0, 0.0, 0.0])
        pos.append(np.tile(place[:3], (t, 1))), quat.append(np.tile(q, (t, 1)))
    clip = clip.with_(
        object_names=tuple(p.body_name for p in props),
        object_pos_w=np.stack(pos, axis=1),
        object_quat_w=np.stack(quat, axis=1),
        object_geometry={p.body_name: {k: v for k, v in dataclasses.asdict(p).items() if k != "name"} for p in props},
    )
    spec, contact = tracking_scene_spec(props, [(p[0], q[0]) for p, q in zip(pos, quat, strict=True)])
    model = spec.compile()
    qpos = clip_qpos(model, clip, props)
    geometry = contact_geometry(model, qpos, contact.bodies, contact.parts)
    frame_links = tuple(CONTACT_FRAME_LINKS[b] for b in contact.bodies)
    return clip.with_(
        contact_body_names=tuple(contact.bodies),
        part_names=tuple(contact.parts),
        contact_labels=derive_labels(geometry.distances, cfg),
        contact_frame_links=frame_links,
        contact_points_w=geometry.part_points_w,
        contact_points_b=geometry.body_points_in(model, qpos, frame_links),
    ).validate()


def parse_prop(text: str) -> tuple[PropCfg, tuple[float, ...] | None]:
    """``KIND[:field=value,...][@x,y,z[,qw,qx,qy,qz]]`` -> (PropCfg, placement or None)."""
    spec, _, at = text.partition("@")
    kind, _, fields = spec.partition(":")
    params: dict = {}
    types = {f.name: f.type for f in dataclasses.fields(PropCfg)}
    for item in filter(None, fields.split(",")):
        key, eq, value = item.partition("=")
        if not eq or key not in types or key == "kind":
            raise ConfigError(
                f"prop {text!r}: {item!r} is not field=value of a PropCfg field; fields: "
                f"{sorted(k for k in types if k != 'kind')}."
            )
        try:
            params[key] = (
                value.lower() in ("1", "true", "yes")
                if types[key] in (bool, "bool")
                else value
                if types[key] in (str, "str")
                else float(value)
            )
        except ValueError as err:
            raise ConfigError(f"prop {text!r}: {key}={value!r} is not a number.") from err
    placement = None
    if at:
        try:
            placement = tuple(float(v) for v in at.split(","))
        except ValueError as err:
            raise ConfigError(f"prop {text!r}: the placement after @ must be numbers x,y,z.") from err
        if len(placement) not in (3, 7):
            raise ConfigError(f"prop {text!r}: the placement needs 3 (x,y,z) or 7 (and qw,qx,qy,qz) numbers.")
    return PropCfg(kind=kind, **params), placement


def label_summary(clip: MotionClip) -> str:
    """One line on a clip's derived labels: which parts, how many frames in contact, which bodies."""
    frames = clip.contact_labels.any(axis=2)  # (T, C)
    bodies = [clip.contact_body_names[b] for b in np.flatnonzero(frames.any(axis=0))]
    return (
        f"contact labels of {len(clip.contact_body_names)} bodies x {len(clip.part_names)} parts "
        f"{list(clip.part_names)}: contact in {int(frames.any(axis=1).sum())} of {clip.num_frames} frames, "
        f"by {bodies}"
    )
