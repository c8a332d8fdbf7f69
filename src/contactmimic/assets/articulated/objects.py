"""Procedural GAPartNet-like articulated objects with exact part annotations.

Four kinds, each a fixed body (a cabinet shell) and one articulated part with a handle:

- ``drawer``: a tray on a slide joint that opens along -x (toward the viewer);
- ``door``: a panel on a vertical hinge at its left or right edge;
- ``dishwasher``: a panel on a horizontal hinge along its bottom edge;
- ``microwave``: a small box on a stand whose door hinges at its side.

Object frame: the closed front face lies in the plane x = 0 and faces -x (where the hand is); the
body extends toward +x, z is up, the object stands on z = 0. Joint positions are 0 when closed and
grow as the part opens. The joint's damping (nominal 80) and friction loss (nominal 5) are explicit
parameters, in N s/m and N for drawers, N m s/rad and N m for doors.

Why the nominal damping is 80 and not the reference's 10: the reference's value is in its own
simulator's units against its own hand. Against ours (the task's relative actions, 1000 N wrist
slides, handle friction 5) a damping of 10, even x4, is opened by every controller, open-loop
replay included: the damping-shift evaluation would measure nothing. We calibrate the damping to
our hand with a two-sided criterion fixed before any policy was trained (``eval.calibration``):
the nominal value is 10 x S, S the smallest power of two for which (a) the open-loop demo replay
(``baselines.TrajectoryTracking``) succeeds on >= 90 % of the seven default objects at x1 and on
<= 50 % at x4 (the shift matters), and (b) the closed-loop scripted controller that adapts
(``baselines.AdaptiveOpener``) succeeds on >= 6 of 7 at x4 (adapting can win). Measured, one
deterministic episode per object (replay x1 / replay x4 / adaptive x4, of 7): S = 1 and 4: 7 / 7 /
7; S = 8: 7 / 3 / 7; S = 16: 7 / 2 / 6; S = 32: 3 / 2 / 4. So S = 8. Tests re-check the rows that
decide it. The friction loss stays 5 (a small stiction that keeps parts where they are left).

Annotations follow GAPartNet's: the part's geoms, the handle's geoms and an oriented handle box
(centre, half sizes, orientation, in the object frame at the closed pose). Every name is fixed
(``body_*``, ``part_*``, ``handle*``, joint ``part_joint``, site ``handle``) so tasks and
importers speak about any object the same way. The handle site's frame: +x is the face's outward
normal, +y the bar's axis.

Collision bits: object geoms have contype 2 and conaffinity 1, so they collide with the hand
(contype 1, conaffinity 2) but never with each other: a drawer slides in its shell on its joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import mujoco
import numpy as np

from contactmimic.errors import check, unknown_name
from contactmimic.sim.spec import rotation_to_quat

KINDS = ("drawer", "door", "dishwasher", "microwave")
JOINT = "part_joint"
HANDLE_SITE = "handle"
PART_BODY = "part"
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 2, 1
DAMPING_CALIBRATION = 8
"""S: the nominal damping in units of the reference's value 10 (see the module docstring)."""
NOMINAL_DAMPING = 10.0 * DAMPING_CALIBRATION
NOMINAL_FRICTIONLOSS = 5.0
PRISMATIC_DEMO_OPENING = 0.5
"""Metres a drawer demo opens, for a drawer of REFERENCE_DEPTH; scaled with the depth."""
REVOLUTE_DEMO_OPENING = math.radians(60.0)
REFERENCE_DEPTH = 0.6
WALL = 0.02
"""Panel thickness of shells, doors and drawer fronts (m)."""


@dataclass(frozen=True)
class HandleCfg:
    """A bar on two posts (``bar``) or a stem with a disc cap (``knob``), centred at (u, v) of the
    part's front face, measured from the face centre in the face's (width, height) axes."""

    kind: Literal["bar", "knob"] = "bar"
    length: float = 0.14
    """Bar length between the posts' outer faces (m); for a knob, the cap diameter."""
    radius: float = 0.012
    standoff: float = 0.055
    """Distance from the face to the bar's axis (or the knob cap's centre)."""
    vertical: bool = False
    """Bar along the face's height axis instead of its width."""
    u: float = 0.0
    v: float = 0.0

    def __post_init__(self) -> None:
        check(self.kind in ("bar", "knob"), f"handle kind must be 'bar' or 'knob', got {self.kind!r}.")
        check(self.length > 2 * self.radius, "handle length must exceed its diameter.")
        check(self.standoff > self.radius + 0.01, "handle standoff must leave a gap behind the handle.")


@dataclass(frozen=True)
class ObjectCfg:
    """One articulated object: a shell of ``size`` (width y, height z, depth x) whose front holds the
    part; ``elevation`` lifts the shell (a microwave on its stand)."""

    name: str
    kind: str
    size: tuple[float, float, float] = (0.6, 0.6, 0.5)
    elevation: float = 0.0
    part_height: float | None = None
    """Drawer front height (drawers only; default: the shell's inner height)."""
    part_z: float = 0.5
    """Drawer front centre height as a fraction of the shell's inner height."""
    hinge_side: Literal["left", "right"] = "left"
    """Doors and microwaves: the hinge edge, seen from the front (left is +y)."""
    handle: HandleCfg = field(default_factory=HandleCfg)
    joint_range: tuple[float, float] | None = None
    """Default: 0.9 x the drawer depth; 100 degrees for doors, 85 for dishwashers, 110 for microwaves."""
    damping: float = NOMINAL_DAMPING
    frictionloss: float = NOMINAL_FRICTIONLOSS
    part_density: float = 300.0
    """kg/m^3 of the part's panels (a light wood composite)."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise unknown_name("object kind", self.kind, KINDS)
        check(all(s > 4 * WALL for s in self.size), f"object {self.name!r}: every size must exceed {4 * WALL} m.")
        check(self.damping >= 0 and self.frictionloss >= 0, "damping and frictionloss must be >= 0.")
        check(self.hinge_side in ("left", "right"), f"hinge_side must be 'left' or 'right', got {self.hinge_side!r}.")
        if self.joint_range is not None:
            check(
                self.joint_range[0] <= 0.0 < self.joint_range[1],
                f"object {self.name!r}: joint_range must contain 0 (closed) and open to > 0.",
            )

    @property
    def prismatic(self) -> bool:
        return self.kind == "drawer"

    @property
    def range(self) -> tuple[float, float]:
        if self.joint_range is not None:
            return self.joint_range
        if self.prismatic:
            return (0.0, 0.9 * (self.size[2] - 2 * WALL))
        degrees = {"door": 100.0, "dishwasher": 85.0, "microwave": 110.0}[self.kind]
        return (0.0, math.radians(degrees))

    @property
    def demo_opening(self) -> float:
        """The scripted opening of the demo: 0.5 m (scaled with depth) or 60 degrees, within range."""
        nominal = PRISMATIC_DEMO_OPENING * self.size[2] / REFERENCE_DEPTH if self.prismatic else REVOLUTE_DEMO_OPENING
        return min(nominal, 0.9 * self.range[1])


@dataclass(frozen=True)
class HandleBox:
    """GAPartNet-style oriented handle box in the object frame (closed pose)."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    """wxyz rotation of the box axes (x: face normal outward, y: handle axis)."""


@dataclass(frozen=True)
class ObjectInfo:
    """What a task needs to know about a built object (names are before any attach prefix)."""

    name: str
    kind: str
    joint: str
    prismatic: bool
    range: tuple[float, float]
    demo_opening: float
    damping: float
    frictionloss: float
    part_geoms: tuple[str, ...]
    handle_geoms: tuple[str, ...]
    body_geoms: tuple[str, ...]
    handle_site: str
    handle_radius: float
    """Radius of the grasped bar (m), or half the thickness of the handle's box."""
    handle_box: HandleBox | None = None

    def __post_init__(self) -> None:
        check(self.range[1] > self.range[0], f"object {self.name!r}: empty joint range {self.range}.")
        check(
            0 < self.demo_opening <= self.range[1] - self.range[0] + 1e-9,
            f"object {self.name!r}: demo opening {self.demo_opening} exceeds the joint range {self.range}.",
        )


def _box(body: mujoco.MjsBody, name: str, center, half, *, density: float | None = None, rgba=None) -> str:
    kwargs = {"density": density} if density is not None else {}
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(center),
        size=list(half),
        contype=OBJECT_CONTYPE,
        conaffinity=OBJECT_CONAFFINITY,
        condim=4,
        rgba=rgba or [0.72, 0.6, 0.45, 1.0],
        **kwargs,
    )
    return name


def _shell(body: mujoco.MjsBody, size, z0: float) -> list[str]:
    """Top, bottom, sides and back of an open-fronted box: x in [0, d], y in [-w/2, w/2]."""
    w, h, d = size
    t = WALL
    zc = z0 + h / 2
    return [
        _box(body, "body_top", (d / 2, 0, z0 + h - t / 2), (d / 2, w / 2, t / 2)),
        _box(body, "body_bottom", (d / 2, 0, z0 + t / 2), (d / 2, w / 2, t / 2)),
        _box(body, "body_left", (d / 2, w / 2 - t / 2, zc), (d / 2, t / 2, h / 2 - t)),
        _box(body, "body_right", (d / 2, -w / 2 + t / 2, zc), (d / 2, t / 2, h / 2 - t)),
        _box(body, "body_back", (d - t / 2, 0, zc), (t / 2, w / 2 - t, h / 2 - t)),
    ]


def _handle(
    part: mujoco.MjsBody,
    cfg: HandleCfg,
    face_center: np.ndarray,
    width_axis: np.ndarray,
    height_axis: np.ndarray,
    density: float,
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Handle geoms on a face whose outward normal is -x in the part frame. Returns the geom names,
    the handle centre and the handle's rotation (columns: outward normal, handle axis, third)."""
    normal = np.array([-1.0, 0.0, 0.0])
    center = face_center + cfg.u * width_axis + cfg.v * height_axis + cfg.standoff * normal
    axis = height_axis if cfg.vertical else width_axis
    rot = np.column_stack([normal, axis, np.cross(normal, axis)])
    rgba = [0.75, 0.75, 0.78, 1.0]
    common = {
        "contype": OBJECT_CONTYPE,
        "conaffinity": OBJECT_CONAFFINITY,
        "condim": 4,
        "rgba": rgba,
        "density": density * 10,
    }
    names = []
    if cfg.kind == "bar":
        half = cfg.length / 2 - cfg.radius
        ends = [center - half * axis, center + half * axis]
        part.add_geom(
            name="handle",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[cfg.radius, 0, 0],
            fromto=[*ends[0], *ends[1]],
            **common,
        )
        names.append("handle")
        for i, end in enumerate(ends):
            post_from = end - (cfg.standoff - WALL / 2) * normal
            part.add_geom(
                name=f"handle_post{i}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=[0.6 * cfg.radius, 0, 0],
                fromto=[*post_from, *end],
                **common,
            )
            names.append(f"handle_post{i}")
    else:
        stem_from = center - (cfg.standoff - WALL / 2) * normal
        part.add_geom(
            name="handle_stem",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[cfg.radius, 0, 0],
            fromto=[*stem_from, *center],
            **common,
        )
        part.add_geom(
            name="handle",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[cfg.length / 2, 0.008, 0],
            pos=list(center),
            zaxis=list(normal),
            **common,
        )
        names += ["handle", "handle_stem"]
    return names, center, rot


def object_spec(cfg: ObjectCfg) -> tuple[mujoco.MjSpec, ObjectInfo]:
    """The object as an ``MjSpec`` (one root body ``body`` fixed to its parent) and its annotation."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = cfg.name
    w, h, d = cfg.size
    t = WALL
    z0 = cfg.elevation
    root = spec.worldbody.add_body(name="body")
    body_geoms = _shell(root, cfg.size, z0)
    if cfg.elevation > 0:
        body_geoms.append(_box(root, "body_stand", (d / 2, 0, z0 / 2), (0.4 * d, 0.4 * w, z0 / 2)))

    _ex, ey, ez = np.eye(3)
    lo, hi = cfg.range
    joint_kwargs = {
        "range": [lo, hi],
        "damping": cfg.damping,
        "frictionloss": cfg.frictionloss,
        "armature": 0.01,
        "limited": True,
    }
    density = cfg.part_density
    if cfg.kind == "drawer":
        hd = cfg.part_height or (h - 2 * t)
        check(hd <= h - 2 * t + 1e-9, f"object {cfg.name!r}: part_height {hd} exceeds the shell's inner height.")
        zc = z0 + t + cfg.part_z * (h - 2 * t - hd) + hd / 2
        part = root.add_body(name=PART_BODY, pos=[0, 0, zc])
        part.add_joint(name=JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1, 0, 0], **joint_kwargs)
        iw, dd = w - 2 * t - 0.004, d - 2 * t
        part_geoms = [
            _box(part, "part_front", (-t / 2, 0, 0), (t / 2, w / 2 - 0.002, hd / 2 - 0.002), density=density),
            _box(part, "part_bottom", (dd / 2, 0, -hd / 2 + t), (dd / 2, iw / 2, t / 2), density=density),
            _box(part, "part_left", (dd / 2, iw / 2 - t / 2, 0), (dd / 2, t / 2, hd / 2 - t), density=density),
            _box(part, "part_right", (dd / 2, -iw / 2 + t / 2, 0), (dd / 2, t / 2, hd / 2 - t), density=density),
            _box(part, "part_back", (dd - t / 2, 0, 0), (t / 2, iw / 2 - t, hd / 2 - t), density=density),
        ]
        face_center, width_axis, height_axis = np.array([-t, 0, 0]), ey, ez
    elif cfg.kind in ("door", "microwave"):
        sign = 1.0 if cfg.hinge_side == "left" else -1.0
        hinge_y = sign * w / 2
        part = root.add_body(name=PART_BODY, pos=[-t, hinge_y, z0 + h / 2])
        # the free edge points toward -sign*y; opening swings it toward -x: axis -sign*z
        part.add_joint(name=JOINT, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -sign], **joint_kwargs)
        part_geoms = [
            _box(part, "part_panel", (t / 2, -sign * w / 2, 0), (t / 2, w / 2 - 0.002, h / 2 - 0.002), density=density)
        ]
        face_center = np.array([0.0, -sign * w / 2, 0.0])
        width_axis, height_axis = ey, ez
    else:  # dishwasher: hinge along the bottom edge, the panel points up; opening tips it toward -x
        # real dishwasher doors hang on counterbalance springs; gravity compensation of the part is
        # the ideal one, so the door stays where it is left (the settle check tests this)
        part = root.add_body(name=PART_BODY, pos=[-t, 0, z0], gravcomp=1.0)
        part.add_joint(name=JOINT, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0], **joint_kwargs)
        part_geoms = [
            _box(part, "part_panel", (t / 2, 0, h / 2), (t / 2, w / 2 - 0.002, h / 2 - 0.002), density=density)
        ]
        face_center = np.array([0.0, 0.0, h / 2])
        width_axis, height_axis = ey, ez
    handle_geoms, center, rot = _handle(part, cfg.handle, face_center, width_axis, height_axis, density)
    part.add_site(name=HANDLE_SITE, pos=center.tolist(), quat=rotation_to_quat(rot), size=[0.01, 0, 0])

    part_origin = np.asarray(part.pos, dtype=float)
    half_along = cfg.handle.length / 2
    box = HandleBox(
        center=tuple((part_origin + center).tolist()),
        half_size=(cfg.handle.standoff / 2 + cfg.handle.radius, half_along, cfg.handle.radius),
        quat=tuple(rotation_to_quat(rot)),
    )
    info = ObjectInfo(
        name=cfg.name,
        kind=cfg.kind,
        joint=JOINT,
        prismatic=cfg.prismatic,
        range=cfg.range,
        demo_opening=cfg.demo_opening,
        damping=cfg.damping,
        frictionloss=cfg.frictionloss,
        part_geoms=tuple(part_geoms),
        handle_geoms=tuple(handle_geoms),
        body_geoms=tuple(body_geoms),
        handle_site=HANDLE_SITE,
        handle_radius=cfg.handle.radius,
        handle_box=box,
    )
    return spec, info


DEFAULT_OBJECTS: dict[str, ObjectCfg] = {
    cfg.name: cfg
    for cfg in (
        ObjectCfg("drawer_wide", "drawer", size=(0.7, 0.35, 0.6), handle=HandleCfg(length=0.18)),
        ObjectCfg(
            "drawer_tall",
            "drawer",
            size=(0.5, 0.8, 0.5),
            part_height=0.25,
            part_z=1.0,
            handle=HandleCfg(length=0.14, radius=0.010, standoff=0.05),
        ),
        ObjectCfg(
            "door_left",
            "door",
            size=(0.45, 0.7, 0.45),
            hinge_side="left",
            handle=HandleCfg(length=0.16, vertical=True, u=-0.17),
        ),
        ObjectCfg(
            "door_right",
            "door",
            size=(0.5, 0.9, 0.5),
            elevation=0.0,
            hinge_side="right",
            handle=HandleCfg(length=0.2, radius=0.013, vertical=True, u=0.19, v=0.1),
        ),
        ObjectCfg(
            "door_wide",
            "door",
            size=(0.65, 0.6, 0.5),
            hinge_side="left",
            handle=HandleCfg(length=0.14, vertical=True, u=-0.26, v=-0.05),
        ),
        ObjectCfg(
            "dishwasher", "dishwasher", size=(0.6, 0.65, 0.55), handle=HandleCfg(length=0.3, radius=0.011, v=0.26)
        ),
        ObjectCfg(
            "microwave",
            "microwave",
            size=(0.5, 0.3, 0.38),
            elevation=0.5,
            hinge_side="left",
            handle=HandleCfg(length=0.15, radius=0.011, vertical=True, u=-0.2, standoff=0.05),
        ),
    )
}
"""Seven default instances, as in the reference study: 2 drawers, 3 doors, 1 dishwasher, 1 microwave."""


def get_object(name: str) -> ObjectCfg:
    if name not in DEFAULT_OBJECTS:
        raise unknown_name("object", name, DEFAULT_OBJECTS)
    return DEFAULT_OBJECTS[name]


def with_dynamics(cfg: ObjectCfg, *, damping: float | None = None, frictionloss: float | None = None) -> ObjectCfg:
    """A copy of ``cfg`` with other joint dynamics."""
    return replace(
        cfg,
        damping=cfg.damping if damping is None else damping,
        frictionloss=cfg.frictionloss if frictionloss is None else frictionloss,
    )
