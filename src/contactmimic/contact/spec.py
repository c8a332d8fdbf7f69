"""Which robot links make up each logical contact body, which geoms make up each object part, and
the MuJoCo sensors that watch every (link, part geom) pair.

Per pair we add one ``contact`` sensor (``body1`` = link, ``geom2`` = part geom, ``reduce=netforce``,
data ``found force``: 4 numbers, the net contact force of all matching contacts in the world frame)
and one ``distance`` sensor (smallest signed surface distance, clipped at ``distance_cutoff``).
Because sensors name a link and a part geom explicitly, floor contact and self contact can never
be counted: neither is ever matched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco

from contactmimic.errors import ConfigError, check, unknown_name

CONTACT_WIDTH = 4  # found (1) + net force (3)
_REDUCE_NETFORCE = 3


def contact_sensor_name(link: str, geom: str) -> str:
    return f"contact:{link}|{geom}"


def distance_sensor_name(link: str, geom: str) -> str:
    return f"distance:{link}|{geom}"


@dataclass(frozen=True)
class ContactSpec:
    """Logical contact bodies B and object parts P: the axes of every label map ``(N, B, P)``."""

    bodies: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Logical body name -> the robot links (MuJoCo body names) that belong to it, merged with OR."""
    parts: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Object part name -> the geoms that make it up."""
    force_threshold: float = 1.0
    """Newtons of net contact force above which a (link, part geom) pair counts as touching."""
    distance_cutoff: float = 0.2
    """Metres: distances are computed up to this and clipped to it beyond."""
    distance_parts: tuple[str, ...] | None = None
    """Parts whose distances are measured (None: all). A distance sensor runs a narrow-phase query
    every physics substep, so a 16-link hand over a many-geom part pays for it; cells of parts left
    out read NaN."""

    def __post_init__(self) -> None:
        check(len(self.bodies) > 0, "ContactSpec.bodies must name at least one logical contact body.")
        check(len(self.parts) > 0, "ContactSpec.parts must name at least one object part.")
        for kind, table in (("body", self.bodies), ("part", self.parts)):
            for name, members in table.items():
                check(
                    isinstance(members, tuple) and len(members) > 0,
                    f"ContactSpec {kind} {name!r} must map to a non-empty tuple of names, got {members!r}.",
                )
        check(self.force_threshold >= 0, f"ContactSpec.force_threshold must be >= 0, got {self.force_threshold}.")
        check(self.distance_cutoff > 0, f"ContactSpec.distance_cutoff must be > 0, got {self.distance_cutoff}.")
        for part in self.distance_parts or ():
            if part not in self.parts:
                raise unknown_name("distance part", part, self.parts)

    @property
    def body_names(self) -> list[str]:
        return list(self.bodies)

    @property
    def part_names(self) -> list[str]:
        return list(self.parts)

    def pairs(self) -> list[tuple[int, int, str, str]]:
        """Every (body index, part index, link, geom) the sensors watch, in sensor order."""
        return [
            (b, p, link, geom)
            for b, links in enumerate(self.bodies.values())
            for p, geoms in enumerate(self.parts.values())
            for link in links
            for geom in geoms
        ]

    def measures_distance(self, part_index: int) -> bool:
        return self.distance_parts is None or self.part_names[part_index] in self.distance_parts

    def body_index(self, name: str) -> int:
        if name not in self.bodies:
            raise unknown_name("contact body", name, self.bodies)
        return self.body_names.index(name)

    def part_index(self, name: str) -> int:
        if name not in self.parts:
            raise unknown_name("object part", name, self.parts)
        return self.part_names.index(name)


def add_contact_sensors(spec: mujoco.MjSpec, contact: ContactSpec) -> None:
    """Add the contact and distance sensors of every (link, part geom) pair to ``spec``; pairs that
    already have their sensors (from another ContactSpec) are left as they are."""
    body_names = {b.name for b in spec.bodies}
    geom_owner = {g.name: g.parent.name for g in spec.geoms if g.name}
    links = {link for members in contact.bodies.values() for link in members}
    for link in links:
        if link not in body_names:
            raise unknown_name("robot link", link, sorted(n for n in body_names if n != "world"))
    for part, geoms in contact.parts.items():
        for geom in geoms:
            if geom not in geom_owner:
                raise unknown_name("part geom", geom, geom_owner)
            if geom_owner[geom] == "world" and geom == "floor":
                raise ConfigError(f"Part {part!r} lists the floor geom; floor contact never counts as contact.")
            if geom_owner[geom] in links:
                raise ConfigError(
                    f"Part {part!r} geom {geom!r} belongs to robot link {geom_owner[geom]!r}; "
                    "self contact never counts as contact."
                )
    # intprm = [data field bits, reduction, slots]; mjtConDataField values are bit positions and
    # reduce="netforce" is 3 in MuJoCo's sensor compiler (none, mindist, maxforce, netforce).
    data_bits = (1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)) | (1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE))
    existing = {s.name for s in spec.sensors}
    for _, p, link, geom in contact.pairs():
        if contact_sensor_name(link, geom) not in existing:  # another ContactSpec may watch this pair
            existing.add(contact_sensor_name(link, geom))
            spec.add_sensor(
                name=contact_sensor_name(link, geom),
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                objname=link,
                reftype=mujoco.mjtObj.mjOBJ_GEOM,
                refname=geom,
                intprm=[data_bits, _REDUCE_NETFORCE, 1],
            )
        if not contact.measures_distance(p) or distance_sensor_name(link, geom) in existing:
            continue
        existing.add(distance_sensor_name(link, geom))
        spec.add_sensor(
            name=distance_sensor_name(link, geom),
            type=mujoco.mjtSensor.mjSENS_GEOMDIST,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=link,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname=geom,
            cutoff=contact.distance_cutoff,
        )


def link_contact_sensor_name(link: str) -> str:
    return f"linkcontact:{link}"


def add_link_contact_sensors(spec: mujoco.MjSpec, links) -> None:
    """One ``contact`` sensor per link matching *any* contact of its geoms (floor and objects alike;
    robot geoms never collide with each other): the net force on the link, for penalties such as
    BeyondMimic's undesired contacts. Names ``linkcontact:<link>``, data ``found force`` as above."""
    body_names = {b.name for b in spec.bodies}
    data_bits = (1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)) | (1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE))
    for link in links:
        if link not in body_names:
            raise unknown_name("robot link", link, sorted(n for n in body_names if n != "world"))
        spec.add_sensor(
            name=link_contact_sensor_name(link),
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=link,
            intprm=[data_bits, _REDUCE_NETFORCE, 1],
        )
