"""Parametric props for human-object interaction clips: chair, table, whiteboard, box.

Each prop is one rigid body (fixed, or free with ``free=True``) whose geoms are named by part, so
contact sensing speaks of ``seat``, ``backrest``, ``legs``, ``top``, ``board``, ``frame``, ``box``.
Frame of every prop: origin on the floor under its centre, +x its front (a chair faces +x: one sits
down moving toward -x), z up; the clip's object pose places that frame. Dimensions in metres.

Collision bits: props have contype 2 and conaffinity 1, so they touch the robot (contype 1,
conaffinity 2) and the floor but not each other; a free prop's conaffinity is 3, so it also rests on
and pushes against the other props (a box on a table; before 2026-12-22 it fell through the table
to the floor at the first step, and ``pick_up_box``'s first training never saw a box to lift).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from contactmimic.errors import check, unknown_name

PROP_CONTYPE, PROP_CONAFFINITY = 2, 1
KINDS = ("chair", "table", "whiteboard", "box")
ORIGINS = ("bottom", "center")


@dataclass(frozen=True)
class PropCfg:
    kind: str
    name: str = ""
    """Body name (default: the kind)."""
    width: float = 0.45
    """Extent along y."""
    depth: float = 0.45
    """Extent along x."""
    height: float = 0.45
    """Seat height (chair), top height (table), board bottom height (whiteboard), box height."""
    backrest_height: float = 0.45
    """Chair only: backrest height above the seat."""
    board_height: float = 0.9
    """Whiteboard only: board height."""
    thickness: float = 0.04
    mass: float = 5.0
    friction: float = 0.8
    free: bool = False
    """A free body (a box to lift) instead of one fixed to the world."""
    origin: str = "bottom"
    """Where the prop's frame (the pose a clip gives it) sits: ``bottom``, on the floor under its
    centre (the library's convention), or ``center``, at the centre of its bounding box (what mocap
    and retargeting tools record for an object: its mesh centroid)."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise unknown_name("prop kind", self.kind, KINDS)
        if self.origin not in ORIGINS:
            raise unknown_name("prop origin", self.origin, ORIGINS)
        for field in ("width", "depth", "height", "thickness", "mass", "friction"):
            check(getattr(self, field) > 0, f"PropCfg.{field} must be > 0, got {getattr(self, field)}.")
        check(self.thickness < min(self.width, self.depth), "PropCfg.thickness must be below width and depth.")

    @property
    def body_name(self) -> str:
        return self.name or self.kind


FREE_SUFFIX = "/free"
"""A free prop's joint is ``<body>/free``."""


def free_joint_name(body_name: str) -> str:
    """The free joint of the prop ``body_name``."""
    return body_name + FREE_SUFFIX


def prop_of_free_joint(joint_name: str) -> str | None:
    """The prop body whose free joint is ``joint_name``, or None for any other joint."""
    return joint_name[: -len(FREE_SUFFIX)] if joint_name.endswith(FREE_SUFFIX) else None


def part_name(body_name: str, part: str, *, num_props: int) -> str:
    """The contact part's name in a scene of ``num_props`` props: the bare part (``seat``) with one
    prop, ``<prop>/<part>`` (``chair/seat``) with several, so parts of two props never collide."""
    return part if num_props == 1 else f"{body_name}/{part}"


def part_geoms(cfg: PropCfg) -> dict[str, tuple[str, ...]]:
    """Part name -> geom names of a prop (the contact spec's ``parts``)."""
    n = cfg.body_name
    legs = tuple(f"{n}/leg{i}" for i in range(4))
    return {
        "chair": {"seat": (f"{n}/seat",), "backrest": (f"{n}/backrest",), "legs": legs},
        "table": {"top": (f"{n}/top",), "legs": legs},
        "whiteboard": {"board": (f"{n}/board",), "frame": (f"{n}/frame0", f"{n}/frame1")},
        "box": {"box": (f"{n}/box",)},
    }[cfg.kind]


def add_prop(spec: mujoco.MjSpec, cfg: PropCfg, *, pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0)) -> mujoco.MjsBody:
    """Add the prop's body to ``spec``'s worldbody at ``pos``/``quat``; returns the body."""
    body = spec.worldbody.add_body(name=cfg.body_name, pos=list(pos), quat=list(quat))
    if cfg.free:
        body.add_freejoint(name=free_joint_name(cfg.body_name))
    boxes = _boxes(cfg)
    if cfg.origin == "center":  # the frame at the bounding box's centre: the geoms sit around it
        low = min(c[2] - h[2] for _, c, h in boxes)
        high = max(c[2] + h[2] for _, c, h in boxes)
        boxes = [(n, (c[0], c[1], c[2] - 0.5 * (low + high)), h) for n, c, h in boxes]
    volume = sum(8 * hx * hy * hz for _, _, (hx, hy, hz) in boxes)
    conaffinity = PROP_CONAFFINITY | PROP_CONTYPE if cfg.free else PROP_CONAFFINITY  # fixed props never meet
    for name, center, half in boxes:
        body.add_geom(
            name=f"{cfg.body_name}/{name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(center),
            size=list(half),
            density=cfg.mass / volume,
            friction=[cfg.friction, 0.005, 0.0001],
            contype=PROP_CONTYPE,
            conaffinity=conaffinity,
            condim=3,
            rgba=[0.6, 0.45, 0.3, 1.0],
        )
    return body


def _legs(cfg: PropCfg, top_z: float) -> list:
    t, hx, hy = cfg.thickness, cfg.depth / 2, cfg.width / 2
    return [
        (f"leg{i}", (sx * (hx - t / 2), sy * (hy - t / 2), top_z / 2), (t / 2, t / 2, top_z / 2))
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)))
    ]


def _boxes(cfg: PropCfg) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]:
    """(part geom, centre, half sizes) in the prop frame."""
    t, hx, hy = cfg.thickness, cfg.depth / 2, cfg.width / 2
    if cfg.kind == "chair":
        seat_z = cfg.height - t / 2
        return [
            ("seat", (0.0, 0.0, seat_z), (hx, hy, t / 2)),
            (
                "backrest",
                (-hx + t / 2, 0.0, cfg.height + cfg.backrest_height / 2),
                (t / 2, hy, cfg.backrest_height / 2),
            ),
            *_legs(cfg, cfg.height - t),
        ]
    if cfg.kind == "table":
        return [("top", (0.0, 0.0, cfg.height - t / 2), (hx, hy, t / 2)), *_legs(cfg, cfg.height - t)]
    if cfg.kind == "whiteboard":  # a board on two posts at its sides, facing +x
        top = cfg.height + cfg.board_height
        return [
            ("board", (0.0, 0.0, cfg.height + cfg.board_height / 2), (t / 2, hy, cfg.board_height / 2)),
            ("frame0", (0.0, hy + t / 2, top / 2), (t / 2, t / 2, top / 2)),
            ("frame1", (0.0, -hy - t / 2, top / 2), (t / 2, t / 2, top / 2)),
        ]
    return [("box", (0.0, 0.0, cfg.height / 2), (hx, hy, cfg.height / 2))]
