"""The ten evaluation motions of CONTACTMimic, as motion specifications the framework solves itself
(``motion.authoring``): the study's motions come from HUMOTO, which is gated and cannot ship.

``MOTIONS[name]()`` returns a spec; ``contactmimic motion author NAME`` (or ``--all``) writes the
clip and its inflated-geometry variant.
"""

from __future__ import annotations

from collections.abc import Callable

from contactmimic.errors import unknown_name
from contactmimic.motion.authoring import MotionSpec
from contactmimic.motion.library import seated, standing

MOTIONS: dict[str, Callable[[], MotionSpec]] = {
    "wipe_whiteboard": standing.wipe_whiteboard,
    "sit_in_front_of_table": seated.sit_in_front_of_table,
    "lean_on_backrest_1": seated.lean_on_backrest_1,
    "lean_on_backrest_2": seated.lean_on_backrest_2,
    "step_foot_on_chair": standing.step_foot_on_chair,
    "sit_on_table": seated.sit_on_table,
    "lean_against_table": standing.lean_against_table,
    "sit_and_squat": seated.sit_and_squat,
    "kick_chair": standing.kick_chair,
    "pick_up_box": standing.pick_up_box,
}


def motion_spec(name: str) -> MotionSpec:
    if name not in MOTIONS:
        raise unknown_name("motion", name, MOTIONS)
    return MOTIONS[name]()
