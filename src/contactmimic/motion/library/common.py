"""Shared pieces of the library's motion specifications: the G1's standing stance and the tracks
every motion uses (planted feet, the pelvis and torso poses).

World frame of every motion: the robot starts standing at the origin facing +x, soles at
(SOLE_X, +-SOLE_Y, 0). Heights below are of the IK sites (``motion.authoring``), measured on the
G1's home pose: pelvis sphere centre 0.704 m (radius 0.07), thigh capsule centres 0.434 m (radius
0.055), hand capsule radius 0.035, torso capsule radius 0.09.
"""

from __future__ import annotations

from contactmimic.motion.keyframes import CONTACT_DEPTH, Key, Track
from contactmimic.quat import from_rpy as rpy_quat

SOLE_X, SOLE_Y = 0.023, 0.118
STAND_Z = 0.69
"""Pelvis site height standing, knees slightly bent (home: 0.704)."""
PELVIS_R, THIGH_R, HAND_R, TORSO_R, SHIN_R, FOOT_R = 0.07, 0.055, 0.035, 0.09, 0.045, 0.01
TOE_X = 0.083
"""The ``<side>_toe`` site (front end of the foot capsules' axes) lies this far ahead of the sole site."""
FLAT = tuple(rpy_quat())
FOOT_COST = 8.0
"""Planted feet weigh most: they must not slide."""


def on_top(height: float, radius: float) -> float:
    """Site height that puts a geom of ``radius`` CONTACT_DEPTH into a surface at ``height``."""
    return height + radius - CONTACT_DEPTH


def q(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> tuple[float, float, float, float]:
    return tuple(rpy_quat(roll, pitch, yaw).tolist())


def foot(side: str, *keys: tuple) -> Track:
    """A sole's track from (t, x, y, z[, yaw]) tuples (flat unless a yaw is given)."""
    out = []
    for k in keys:
        t, x, y, z = k[:4]
        out.append(Key(t, (x, y, z), q(yaw=k[4]) if len(k) > 4 else FLAT))
    return Track(f"{side}_sole", tuple(out), position_cost=FOOT_COST, orientation_cost=2.0)


def planted_feet(x: float = 0.0, y: float = 0.0) -> tuple[Track, Track]:
    """Both soles planted all motion long at the stance around (x, y)."""
    return (foot("left", (0.0, x + SOLE_X, y + SOLE_Y, 0.0)), foot("right", (0.0, x + SOLE_X, y - SOLE_Y, 0.0)))


def pelvis(*keys: tuple, orientation_cost: float = 1.0) -> Track:
    """The pelvis from (t, x, y, z[, pitch[, yaw]]) tuples; pitch > 0 leans forward."""
    out = [
        Key(k[0], tuple(k[1:4]), q(pitch=k[4] if len(k) > 4 else 0.0, yaw=k[5] if len(k) > 5 else 0.0)) for k in keys
    ]
    return Track("pelvis", tuple(out), position_cost=4.0, orientation_cost=orientation_cost)


def torso(*keys: tuple, position_cost: float = 0.0, orientation_cost: float = 1.0, site: str = "torso") -> Track:
    """The torso's orientation (and, with ``position_cost``, its position) from (t, x, y, z, pitch)."""
    out = [Key(k[0], tuple(k[1:4]), q(pitch=k[4] if len(k) > 4 else 0.0)) for k in keys]
    return Track(site, tuple(out), position_cost=position_cost, orientation_cost=orientation_cost)


def point(site: str, *keys: tuple, cost: float = 2.0, start: float | None = None) -> Track:
    """A position-only track of ``site`` from (t, x, y, z) tuples; (t, None, None, None) is where the
    site was at ``start`` (see ``Track.start``)."""
    out = tuple(Key(k[0], None if k[1] is None else tuple(k[1:4])) for k in keys)
    return Track(site, out, position_cost=cost, start=start)
