"""The G1's tracked sites: the frames that motion authoring (IK targets) and retargeting track.

Sites are added at the centres of the G1's collision geoms (``pelvis``, ``torso``, ``left_thigh``
..., ``left_hand``), at the middle of each sole (``left_sole``) and at the back of the torso
(``back``), at the far end of each hand capsule (``left_hand_tip``: a sphere of the capsule's
radius, where a reaching hand touches), at the front end of each foot (``left_toe``, on the foot
capsules' axis), at joint centres (``left_knee_pt`` ...: ``JOINT_SITES``), each oriented as its
body (not as the geom: a capsule's frame is turned along its axis), so an orientation target is
the body's. Why here: the table names G1 links and geoms, so it belongs to the robot, not to the
robot-agnostic motion package.
"""

from __future__ import annotations

import mujoco
import numpy as np

from contactmimic.errors import ConfigError

GEOM_SITES = {
    "pelvis": "pelvis_collision",
    "torso": "torso_collision",
    "head": "head_collision",
    **{
        f"{s}_{name}": f"{s}_{geom}_collision"
        for s in ("left", "right")
        for name, geom in (
            ("hip", "hip"),
            ("thigh", "thigh"),
            ("shin", "shin"),
            ("upper_arm", "shoulder_yaw"),
            ("forearm", "elbow_yaw"),
            ("hand", "hand"),
        )
    },
}
"""Site name -> the G1 collision geom whose centre it marks."""
SOLE_GEOMS = tuple(f"foot{i}_collision" for i in range(1, 8))
JOINT_SITES = {
    "hip_pt": "hip_pitch_link",
    "knee_pt": "knee_link",
    "ankle_pt": "ankle_pitch_link",
    "shoulder_pt": "shoulder_pitch_link",
    "elbow_pt": "elbow_link",
    "wrist_pt": "wrist_roll_link",
}
"""Joint-centre sites ``<side>_<name>`` at the origin of the link ``<side>_<link>``."""
EXTRA_SITES = (
    "left_sole",
    "right_sole",
    "left_toe",
    "right_toe",
    "left_hand_tip",
    "right_hand_tip",
    "back",
    *(f"{side}_{site}" for side in ("left", "right") for site in JOINT_SITES),
)


def site_radius(model: mujoco.MjModel, site: str) -> float:
    """Radius (m) of the collision geom a geom site marks (sphere or capsule)."""
    if site not in GEOM_SITES:
        raise ConfigError(f"site {site!r} has no collision geom; geom sites: {sorted(GEOM_SITES)}.")
    return float(model.geom_size[model.geom(GEOM_SITES[site]).id][0])


def add_ik_sites(spec: mujoco.MjSpec) -> None:
    """Add the tracked sites to a spec holding the G1 (see the module docstring)."""
    model = spec.compile()
    for site, geom in GEOM_SITES.items():
        g = model.geom(geom)
        body = spec.body(model.body(int(g.bodyid[0])).name)
        body.add_site(name=site, pos=g.pos.tolist(), size=[0.01, 0, 0])  # oriented as its body
    for side in ("left", "right"):
        geoms = [model.geom(f"{side}_{g}") for g in SOLE_GEOMS]
        centre = np.mean([g.pos for g in geoms], axis=0)
        bottom = min(float(g.pos[2] - g.size[0]) for g in geoms)
        spec.body(f"{side}_ankle_roll_link").add_site(
            name=f"{side}_sole", pos=[centre[0], centre[1], bottom], size=[0.01, 0, 0]
        )
        ends = [_capsule_ends(g) for g in geoms]
        front = max((e for pair in ends for e in pair), key=lambda e: float(e[0]))
        spec.body(f"{side}_ankle_roll_link").add_site(
            name=f"{side}_toe", pos=[front[0], centre[1], front[2]], size=[0.01, 0, 0]
        )
    for side in ("left", "right"):  # the hand capsule's far end: where a reaching hand touches
        tip = max(_capsule_ends(model.geom(f"{side}_hand_collision")), key=lambda e: float(np.linalg.norm(e)))
        spec.body(f"{side}_wrist_yaw_link").add_site(name=f"{side}_hand_tip", pos=tip.tolist(), size=[0.01, 0, 0])
    for side in ("left", "right"):  # joint centres (retargeting targets of the performer's joints)
        for site, link in JOINT_SITES.items():
            spec.body(f"{side}_{link}").add_site(name=f"{side}_{site}", pos=[0.0, 0.0, 0.0], size=[0.01, 0, 0])
    torso = model.geom("torso_collision")
    back = torso.pos - np.array([float(torso.size[0]), 0.0, 0.0])  # the capsule's rear surface (torso -x)
    spec.body("torso_link").add_site(name="back", pos=back.tolist(), size=[0.01, 0, 0])


def _capsule_ends(geom) -> tuple[np.ndarray, np.ndarray]:
    """The two end points of a capsule's axis, in its body's frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, geom.quat)
    axis = float(geom.size[1]) * rot.reshape(3, 3)[:, 2]
    return geom.pos + axis, geom.pos - axis
