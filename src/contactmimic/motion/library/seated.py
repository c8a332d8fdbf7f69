"""The library's seated motions: on a chair (sit and squat, sit in front of a table, two ways of
leaning on the backrest) and on a table.

The chair stands behind the robot (its front, +x, toward the robot's back); seated, the pelvis is
at SEATED_X over the seat and the soles stay planted where the robot stood.
"""

from __future__ import annotations

from contactmimic.assets.props import PropCfg
from contactmimic.motion.keyframes import CONTACT_DEPTH, ContactWindow, Key, MotionSpec, PlacedProp
from contactmimic.motion.library.common import (
    HAND_R,
    PELVIS_R,
    STAND_Z,
    on_top,
    pelvis,
    planted_feet,
    point,
    torso,
)

CHAIR = PropCfg("chair", width=0.5, depth=0.35, height=0.32, backrest_height=0.45, thickness=0.03)
CHAIR_X = -0.27
"""Chair origin: seat x in [-0.445, -0.095], backrest front face at x = -0.415."""
BACKREST_FACE_X = CHAIR_X - CHAIR.depth / 2 + CHAIR.thickness
SEATED_X = -0.30
SQUAT_X = -0.19
"""Pelvis x of a squat over the feet (torso pitched 40 degrees): the CoM stays within a centimetre of the
heels, so sitting down passes through it before backing onto the seat, and rising leans forward
into it (motion.balance)."""
SEAT_DEPTH = 0.009
"""The pelvis sits this much deeper than CONTACT_DEPTH, so the hip capsules beside it touch the seat too."""


def _seated_z(height: float) -> float:
    return on_top(height, PELVIS_R) - SEAT_DEPTH


def _chair() -> PlacedProp:
    return PlacedProp(CHAIR, (Key(0.0, (CHAIR_X, 0.0, 0.0)),))


def _sit_down(
    seat_z: float, seat_height: float = CHAIR.height, x: float = SEATED_X, squat_x: float = SQUAT_X, pitch: float = 0.0
) -> tuple[tuple, ...]:
    """Pelvis keys from standing (0.5 s) down through the squat over the feet (1.9 s) and back onto
    the seat (2.3 s), so the CoM leaves the feet's support only in the last 0.2 s before the seat
    carries it; ``pitch`` is the seated pelvis's (degrees forward)."""
    return ((0.5, 0, 0, STAND_Z), (1.9, squat_x, 0, seat_height + 0.20, 20), (2.3, x, 0, seat_z, pitch))


def _seat_windows(start: float, end: float, part: str = "seat") -> tuple[ContactWindow, ...]:
    return tuple(ContactWindow(b, part, start, end) for b in ("pelvis", "left_hip", "right_hip"))


def sit_and_squat() -> MotionSpec:
    seat_z = _seated_z(CHAIR.height)
    return MotionSpec(
        "sit_and_squat",
        "sits down until the pelvis touches the seat, rises into a squat without sitting, stands",
        8.0,
        (_chair(),),
        (
            *planted_feet(),
            pelvis(
                *_sit_down(seat_z, pitch=20),
                (3.5, SEATED_X, 0, seat_z, 20),
                (4.0, SQUAT_X, 0, CHAIR.height + 0.17, 20),
                (6.0, SQUAT_X, 0, CHAIR.height + 0.17, 20),
                (7.5, 0, 0, STAND_Z),
            ),
            torso(
                (0.5, 0, 0, 0, 0),
                (1.5, 0, 0, 0, 40),
                (2.4, 0, 0, 0, 30),
                (3.0, 0, 0, 0, 30),
                (3.5, 0, 0, 0, 45),
                (4.2, 0, 0, 0, 40),
                (6.0, 0, 0, 0, 40),
                (7.5, 0, 0, 0, 0),
            ),
        ),
        contacts=_seat_windows(2.2, 4.0),
        balance=False,
    )  # the balance IK holds it (8 cm for 0.1 s) but drives the pelvis 5 cm into the seat


def sit_in_front_of_table() -> MotionSpec:
    table = PropCfg("table", width=0.8, depth=0.5, height=0.55, thickness=0.04)
    top = on_top(table.height, HAND_R)
    seat_z = _seated_z(CHAIR.height)
    hands = [
        point(
            f"{side}_hand_tip",
            (4.0, 0.12, y, 0.70),
            (4.6, 0.24, y, top),
            (6.4, 0.24, y, top),
            (7.0, 0.12, y, 0.70),
            (7.6, None, None, None),
            start=3.4,
        )
        for side, y in (("left", 0.2), ("right", -0.2))
    ]
    return MotionSpec(
        "sit_in_front_of_table",
        "sits down on a chair in front of a table and rests both wrists on the table top",
        9.0,
        (_chair(), PlacedProp(table, (Key(0.0, (0.44, 0.0, 0.0)),))),
        (
            *planted_feet(),
            pelvis(*_sit_down(seat_z)),
            torso(
                (0.5, 0, 0, 0, 0),
                (1.5, 0, 0, 0, 40),
                (2.5, 0, 0, 0, 15),
                (4.6, 0, 0, 0, 20),
                (6.4, 0, 0, 0, 20),
                (7.6, 0, 0, 0, 10),
            ),
            *hands,
        ),
        contacts=(
            *_seat_windows(2.2, 9.0, "chair/seat"),
            ContactWindow("left_wrist", "table/top", 4.4, 6.9),
            ContactWindow("right_wrist", "table/top", 4.4, 6.9),
        ),
        balance=False,
    )  # the balance IK breaks its label agreement (0.91) and the inflated variant (5.2 cm)


def lean_on_backrest_1() -> MotionSpec:
    """Upright: the back of the torso meets the backrest."""
    seat_z = _seated_z(CHAIR.height)
    back_x = BACKREST_FACE_X - CONTACT_DEPTH
    return MotionSpec(
        "lean_on_backrest_1",
        "sits down, leans back until the torso rests on the backrest, sits up again",
        8.0,
        (_chair(),),
        (
            *planted_feet(),
            pelvis(*_sit_down(seat_z)),
            torso(
                (0.5, 0, 0, 0, 0),
                (1.5, 0, 0, 0, 40),
                (2.5, 0, 0, 0, 10),
                (4.0, 0, 0, 0, -8),
                (6.0, 0, 0, 0, -8),
                (7.0, 0, 0, 0, 5),
            ),
            point(
                "back",
                (4.0, back_x, 0.0, seat_z + 0.25),
                (6.0, back_x, 0.0, seat_z + 0.25),
                (6.2, back_x + 0.06, 0.0, seat_z + 0.25),
                (7.0, None, None, None),
                start=2.8,
            ),
        ),
        contacts=(*_seat_windows(2.2, 8.0), ContactWindow("torso", "backrest", 3.9, 6.6)),
        balance=False,
    )  # the balance IK moves its inflated variant 6.2 cm off


def lean_on_backrest_2() -> MotionSpec:
    """Slouched: the pelvis slides forward on the seat and the torso reclines until the back and
    both shoulders rest on the backrest."""
    seat_z = _seated_z(CHAIR.height)
    x = SEATED_X + 0.06
    arm_x = BACKREST_FACE_X + 0.035 - CONTACT_DEPTH  # upper-arm capsule centre (radius 0.035)
    arms = [
        point(
            f"{side}_upper_arm",
            (4.2, arm_x, y, seat_z + 0.24),
            (6.0, arm_x, y, seat_z + 0.24),
            (6.2, arm_x + 0.06, y, seat_z + 0.24),
            (7.0, None, None, None),
            start=2.8,
        )
        for side, y in (("left", 0.17), ("right", -0.17))
    ]
    back_x = BACKREST_FACE_X - CONTACT_DEPTH
    back = point(
        "back",
        (4.2, back_x, 0.0, seat_z + 0.2),
        (6.0, back_x, 0.0, seat_z + 0.2),
        (6.2, back_x + 0.06, 0.0, seat_z + 0.2),
        (7.0, None, None, None),
        start=2.8,
        cost=1.0,
    )
    return MotionSpec(
        "lean_on_backrest_2",
        "sits down, slides forward and reclines with the back, shoulders and arms on the backrest",
        8.0,
        (_chair(),),
        (
            *planted_feet(),
            pelvis(*_sit_down(seat_z), (4.2, x, 0, seat_z, -10), (6.0, x, 0, seat_z, -10), (7.0, x, 0, seat_z)),
            torso(
                (0.5, 0, 0, 0, 0),
                (1.5, 0, 0, 0, 40),
                (2.5, 0, 0, 0, 10),
                (4.2, 0, 0, 0, -25),
                (6.0, 0, 0, 0, -25),
                (6.3, 0, 0, 0, -15),
                (7.0, 0, 0, 0, 5),
            ),
            *arms,
            back,
        ),
        contacts=(
            *_seat_windows(2.2, 8.0),
            *(
                ContactWindow(b, "backrest", 3.9, 6.6)
                for b in ("torso", "left_shoulder", "right_shoulder", "left_wrist", "right_wrist")
            ),
        ),
        balance=False,
    )  # the balance IK breaks its label agreement (0.90) and the inflated variant (5.6 cm)


def sit_on_table() -> MotionSpec:
    table = PropCfg("table", width=0.9, depth=0.5, height=0.45, thickness=0.04)
    seat_z = _seated_z(table.height)
    return MotionSpec(
        "sit_on_table",
        "backs up to a table, sits on its top edge, stands up again",
        8.0,
        (PlacedProp(table, (Key(0.0, (-0.47, 0.0, 0.0)),)),),
        (
            *planted_feet(),
            pelvis(
                *_sit_down(seat_z, table.height, -0.30, squat_x=-0.14),
                (5.3, -0.30, 0, seat_z),
                (5.7, -0.14, 0, table.height + 0.20, 20),
                (7.5, 0, 0, STAND_Z),
            ),
            torso(
                (0.5, 0, 0, 0, 0),
                (1.5, 0, 0, 0, 40),
                (2.5, 0, 0, 0, 5),
                (5.0, 0, 0, 0, 5),
                (5.3, 0, 0, 0, 40),
                (6.5, 0, 0, 0, 25),
                (7.5, 0, 0, 0, 0),
            ),
        ),
        contacts=_seat_windows(2.2, 6.0, "top"),
        balance=False,
    )  # the balance IK does not hold it (12 cm) and drives the thighs 4 cm into the table
