"""The one normalization every imported articulated object ends in, and the atomic writer.

The sources (``mjcf.py``: a standalone MJCF file; ``urdf.py``: a GAPartNet / PartNet-Mobility
folder) build a ``mujoco.MjSpec``; ``prepare_object`` normalizes it:

- one fixed root body (a free base is fixed in place; several top-level bodies are gathered under
  a new root; floor planes are dropped);
- every colliding geom gets the object collision bits (contype 2, conaffinity 1: touches the hand,
  never the object itself); visual-only geoms stay visual;
- the target joint (hinge or slide) gets explicit damping and friction loss (nominal 10 and 5);
  any other hinge or slide joint gets them too, so nothing else drifts;
- a ``handle`` site is placed at the handle's centre with the task's frame convention: +x is the
  direction the handle moves when the part opens (the face's outward normal), +y the handle's long
  axis (the principal axis of its geoms' boxes);
- the settle check runs; an object that fails it is rejected, saying why, and nothing is written.

``write_object`` writes the output directory atomically (a temporary sibling, then a rename), so a
failed import never leaves half an object behind and never replaces a good one.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.assets.articulated.library import OBJECT_JSON, OBJECT_XML, info_to_json
from contactmimic.assets.articulated.objects import (
    NOMINAL_DAMPING,
    NOMINAL_FRICTIONLOSS,
    OBJECT_CONAFFINITY,
    OBJECT_CONTYPE,
    PRISMATIC_DEMO_OPENING,
    REVOLUTE_DEMO_OPENING,
    HandleBox,
    ObjectInfo,
)
from contactmimic.assets.articulated.settle import settle_check
from contactmimic.errors import ConfigError, unknown_name
from contactmimic.sim.spec import rotation_to_quat

log = logging.getLogger(__name__)
HANDLE_SITE = "handle"
HANDLE_MAX_HALF_EXTENT = 0.2
"""A handle found from a site is made of geoms no larger than this (m, half extent)."""
SITE_MARGIN = 0.05
MOVABLE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _normalize_root(spec: mujoco.MjSpec) -> tuple[mujoco.MjSpec, list[str]]:
    """One fixed root body; returns the (possibly new) spec and notes on what changed."""
    notes = []
    for body in spec.bodies:
        for joint in list(body.joints):
            if joint.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(joint)
                notes.append(f"fixed the free base of body {body.name!r}")
    for geom in list(spec.worldbody.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            spec.delete(geom)
            notes.append("dropped a floor plane")
        else:
            raise ConfigError(
                f"object import: geom {geom.name or '(unnamed)'!r} sits directly in the worldbody; "
                "put the object's base geoms in a body."
            )
    tops = list(spec.worldbody.bodies)
    if not tops:
        raise ConfigError("object import: the MJCF has no bodies.")
    if len(tops) == 1 and not tops[0].joints:
        return spec, notes
    # wrap the top-level bodies in the XML rather than attaching them one by one: each attach copies
    # the source's default classes again, and the written file then repeats them (a load error)
    import xml.etree.ElementTree as ET

    tree = ET.fromstring(spec.to_xml())
    world = tree.find("worldbody")
    root = ET.Element("body", name="object_base")
    for child in list(world):
        if child.tag == "body":
            world.remove(child)
            root.append(child)
    world.append(root)
    new = mujoco.MjSpec.from_string(ET.tostring(tree, encoding="unicode"))
    notes.append(f"gathered {len(tops)} top-level bodies under a fixed root 'object_base'")
    return new, notes


def _joint_names(model: mujoco.MjModel, types=MOVABLE) -> list[str]:
    return [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(model.njnt)
        if int(model.jnt_type[j]) in types
    ]


def _subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def geom_corners(model: mujoco.MjModel, data: mujoco.MjData, gid: int) -> np.ndarray:
    """(8, 3) world corners of a geom's bounding box."""
    center, half = model.geom_aabb[gid, :3], model.geom_aabb[gid, 3:]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    local = center + signs * half
    return data.geom_xpos[gid] + local @ data.geom_xmat[gid].reshape(3, 3).T


def _resolve_handle(model: mujoco.MjModel, data: mujoco.MjData, handle: str) -> tuple[list[int], np.ndarray, int]:
    """(handle geom ids, (M, 3) points spanning the handle, body id) of a geom, body or site name."""
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, handle)
    if gid >= 0:
        return [gid], geom_corners(model, data, gid), int(model.geom_bodyid[gid])
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, handle)
    if bid > 0:
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bid]
        if not geoms:
            raise ConfigError(f"object import: handle body {handle!r} has no geoms to grasp.")
        return geoms, np.concatenate([geom_corners(model, data, g) for g in geoms]), bid
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, handle)
    if sid >= 0:  # a handle marked only by a site: the small geoms of its body around it
        bid = int(model.site_bodyid[sid])
        site = data.site_xpos[sid]
        near = []
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != bid or not (model.geom_contype[g] or model.geom_conaffinity[g]):
                continue
            corners = geom_corners(model, data, g)
            small = np.ptp(corners, axis=0).max() <= 2 * HANDLE_MAX_HALF_EXTENT
            low, high = corners.min(axis=0) - SITE_MARGIN, corners.max(axis=0) + SITE_MARGIN
            close = bool(np.all(site >= low) and np.all(site <= high))
            if small and close:
                near.append(g)
        if not near:
            raise ConfigError(
                f"object import: no small colliding geom lies within {SITE_MARGIN} m of handle site "
                f"{handle!r}; name the handle's geom or body instead."
            )
        return near, np.concatenate([geom_corners(model, data, g) for g in near]), bid
    names = [
        mujoco.mj_id2name(model, t, i)
        for t, n in (
            (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
            (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
            (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        )
        for i in range(n)
    ]
    raise unknown_name("handle (geom, body or site)", handle, [n for n in names if n and n != "world"])


def _handle_frame(
    points: np.ndarray, opening_dir: np.ndarray, joint_axis: np.ndarray, revolute: bool
) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre, rotation [outward, long axis, third], radius) of the handle."""
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    cov = np.cov((points - center).T)
    eigval, eigvec = np.linalg.eigh(cov)
    long_axis = eigvec[:, -1]
    if eigval[-1] < 1.5 * eigval[-2]:  # no clear long axis (a knob, a site): bars run along the hinge
        long_axis = joint_axis if revolute else np.cross([0.0, 0.0, 1.0], opening_dir)
        if np.linalg.norm(long_axis) < 1e-6:
            long_axis = np.array([0.0, 1.0, 0.0])
    long_axis = long_axis / np.linalg.norm(long_axis)
    outward = opening_dir - (opening_dir @ long_axis) * long_axis
    if np.linalg.norm(outward) < 1e-6:
        raise ConfigError(
            "object import: the handle moves along its own long axis when the part opens; "
            "cannot tell which way the handle faces."
        )
    outward /= np.linalg.norm(outward)
    third = np.cross(outward, long_axis)
    rot = np.column_stack([outward, long_axis, third])
    thickness = np.ptp((points - center) @ third)
    return center, rot, float(np.clip(thickness / 2, 0.005, 0.03))


def _body_spec(spec: mujoco.MjSpec, name: str) -> mujoco.MjsBody:
    for body in spec.bodies:
        if body.name == name:
            return body
    raise ConfigError(f"object import: body {name!r} vanished while normalizing.")


def largest_motion_joint(model: mujoco.MjModel) -> str:
    """The hinge or slide joint whose part moves the most over its range: the range itself for a
    slide (m), the range times the farthest geom of the moved subtree from the axis for a hinge."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    best, best_travel = None, -1.0
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in MOVABLE:
            continue
        span = float(model.jnt_range[j, 1] - model.jnt_range[j, 0]) if model.jnt_limited[j] else 0.5
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE):
            moved = _subtree_bodies(model, int(model.jnt_bodyid[j]))
            axis, anchor = data.xaxis[j], data.xanchor[j]
            reach = [
                np.linalg.norm(np.cross(axis, data.geom_xpos[g] - anchor))
                for g in range(model.ngeom)
                if model.geom_bodyid[g] in moved
            ]
            span *= max(reach, default=0.0)
        if span > best_travel:
            best, best_travel = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j), span
    if best is None:
        raise ConfigError("object import: the object has no hinge or slide joint to open.")
    return best


def prepare_object(
    spec: mujoco.MjSpec,
    *,
    name: str,
    joint: str | None,
    handle: str,
    damping: float = NOMINAL_DAMPING,
    frictionloss: float = NOMINAL_FRICTIONLOSS,
) -> tuple[mujoco.MjSpec, ObjectInfo, dict]:
    """Normalize ``spec`` (see the module docstring) and annotate it; raises ConfigError on bad input.
    ``joint=None`` picks the part with the largest motion range (``largest_motion_joint``)."""
    spec, notes = _normalize_root(spec)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the empty attach prefix of _normalize_root
            model = spec.compile()
    except Exception as err:
        raise ConfigError(f"object import: the object does not compile: {err}") from err
    if joint is None:
        joint = largest_motion_joint(model)
        notes.append(f"picked joint {joint!r}: the largest motion range")
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if jid < 0 or int(model.jnt_type[jid]) not in MOVABLE:
        raise unknown_name("target joint (hinge or slide)", joint, _joint_names(model))
    revolute = int(model.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_HINGE)
    if model.jnt_limited[jid]:
        lo, hi = (float(v) for v in model.jnt_range[jid])
    else:
        lo, hi = (0.0, math.pi) if revolute else (0.0, 0.5)
        notes.append(f"joint {joint!r} had no range; gave it [{lo}, {hi:.3g}]")
    if lo < 0.0 <= hi <= 1e-9:  # opens toward negative values: the same joint with its axis reversed
        target = next(j for j in spec.joints if j.name == joint)
        target.axis = [-float(a) for a in target.axis]
        unit = 180.0 / math.pi if revolute and spec.compiler.degree else 1.0
        target.range = [-hi * unit, -lo * unit]
        lo, hi = -hi, -lo
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = spec.compile()
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        notes.append(
            f"joint {joint!r} opens toward negative values; its axis was reversed so the opening reads "
            f"as a positive value in [{lo:.3g}, {hi:.3g}] (the same motion)"
        )
    if not lo <= 0.0 < hi:
        raise ConfigError(
            f"object import: joint {joint!r} range [{lo:.3g}, {hi:.3g}] must contain 0 (the closed "
            "pose) at one of its ends or inside."
        )
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    handle_geoms, points, handle_body = _resolve_handle(model, data, handle)
    part_body = int(model.jnt_bodyid[jid])
    moving = _subtree_bodies(model, part_body)
    if handle_body not in moving:
        raise ConfigError(
            f"object import: handle {handle!r} is not moved by joint {joint!r} (it belongs to body "
            f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, handle_body)!r})."
        )
    axis, anchor = data.xaxis[jid].copy(), data.xanchor[jid].copy()
    center0 = 0.5 * (points.min(axis=0) + points.max(axis=0))
    opening_dir = np.cross(axis, center0 - anchor) if revolute else axis
    if np.linalg.norm(opening_dir) < 1e-6:
        raise ConfigError(f"object import: handle {handle!r} lies on the axis of joint {joint!r}; it would not move.")
    opening_dir = opening_dir / np.linalg.norm(opening_dir)
    center, rot, radius = _handle_frame(points, opening_dir, axis, revolute)

    # annotate in the spec: dynamics, collision bits, the handle site
    geom_names = {}
    for g, geom in enumerate(spec.geoms):
        if not geom.name:
            geom.name = f"geom{g}"
        geom_names[g] = geom.name
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = OBJECT_CONTYPE, OBJECT_CONAFFINITY
    for j in spec.joints:
        if int(j.type) in MOVABLE:
            # MuJoCo 4 joint damping is a polynomial in velocity; its first coefficient is the linear one
            coeffs = np.array(j.damping, dtype=float)
            coeffs[0] = max(coeffs[0], damping) if j.name != joint else damping
            j.damping = coeffs
            j.frictionloss = max(j.frictionloss, frictionloss) if j.name != joint else frictionloss
        if j.name == joint:  # the spec keeps the source's angle unit
            unit = 180.0 / math.pi if revolute and spec.compiler.degree else 1.0
            j.range, j.limited = [lo * unit, hi * unit], True
    body_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, handle_body)
    body_pos, body_rot = data.xpos[handle_body], data.xmat[handle_body].reshape(3, 3)
    site_name = HANDLE_SITE if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HANDLE_SITE) < 0 else "cm_handle"
    _body_spec(spec, body_name).add_site(
        name=site_name,
        pos=(body_rot.T @ (center - body_pos)).tolist(),
        quat=rotation_to_quat(body_rot.T @ rot),
        size=[0.01, 0, 0],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = spec.compile()
    colliding = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    handle_set = set(handle_geoms)
    handle_names = tuple(geom_names[g] for g in handle_geoms if g in colliding)
    if not handle_names:
        raise ConfigError(f"object import: handle {handle!r} has no colliding geom; the hand could not touch it.")
    part_names = tuple(geom_names[g] for g in colliding if model.geom_bodyid[g] in moving and g not in handle_set)
    if not part_names:
        raise ConfigError(
            f"object import: joint {joint!r} moves no colliding geom besides the handle; "
            "the part needs a body the hand can also touch."
        )
    body_names = tuple(geom_names[g] for g in colliding if model.geom_bodyid[g] not in moving)
    span = hi - lo
    opening = min(REVOLUTE_DEMO_OPENING if revolute else PRISMATIC_DEMO_OPENING, 0.9 * span)
    extent = (points - center) @ rot
    box = HandleBox(
        center=tuple(center.tolist()),
        half_size=tuple((0.5 * np.ptp(extent, axis=0)).tolist()),
        quat=tuple(rotation_to_quat(rot)),
    )
    info = ObjectInfo(
        name=name,
        kind="revolute" if revolute else "prismatic",
        joint=joint,
        prismatic=not revolute,
        range=(lo, hi),
        demo_opening=opening,
        damping=damping,
        frictionloss=frictionloss,
        part_geoms=part_names,
        handle_geoms=handle_names,
        body_geoms=body_names,
        handle_site=site_name,
        handle_radius=radius,
        handle_box=box,
    )
    report = settle_check(spec, joint, (0.0, opening))
    if not report.passed:
        raise ConfigError(f"object import: the object fails the settle check: {report.reason}")
    part_mass = float(sum(model.body_mass[b] for b in moving))
    summary = {
        "name": name,
        "joint": joint,
        "joint_type": info.kind,
        "range": [lo, hi],
        "demo_opening": opening,
        "handle": handle,
        "handle_geoms": list(handle_names),
        "handle_radius": radius,
        "part_mass_kg": part_mass,
        "total_mass_kg": float(model.body_mass.sum()),
        "damping": damping,
        "frictionloss": frictionloss,
        "settle_drift": report.max_drift,
        "notes": notes,
    }
    return spec, info, summary


def write_object(
    spec: mujoco.MjSpec,
    info: ObjectInfo,
    out: str | Path,
    assets: dict[str, bytes] | None = None,
    places: dict[str, str] | None = None,
) -> Path:
    """Write ``object.xml``, ``object.json`` and the asset files to ``out``, atomically. ``places``:
    the spec's absolute asset paths -> their paths in ``out`` (written into the XML)."""
    out = Path(out)
    if out.exists() and not (out / OBJECT_JSON).is_file():
        raise ConfigError(f"object import: {out} exists and is not an imported object; refusing to overwrite it.")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.tmp"))
    try:
        for rel, blob in (assets or {}).items():
            target = tmp / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(blob)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                xml = spec.to_xml()
            except Exception as err:  # MuJoCo compiles to write; a file it cannot open surfaces here
                raise ConfigError(f"object import: the object cannot be written: {err}") from err
        for absolute, relative in (places or {}).items():
            xml = xml.replace(f'file="{absolute}"', f'file="{relative}"')
        (tmp / OBJECT_XML).write_text(xml)
        (tmp / OBJECT_JSON).write_text(json.dumps(info_to_json(info), indent=2))
        try:
            mujoco.MjSpec.from_file(str(tmp / OBJECT_XML)).compile()  # what we wrote must load
        except Exception as err:
            raise ConfigError(f"object import: the written object does not load ({err}); nothing was written.") from err
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(out, old)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out
