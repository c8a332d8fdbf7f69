"""The library's standing motions: wiping a whiteboard, leaning against a table, stepping onto a
chair, kicking a (free) chair, picking up a (free) box from a table.

Props in front of the robot face it (turned 180 degrees about z: their front, +x, toward -x).
"""

from __future__ import annotations

import math

from contactmimic.assets.props import PropCfg
from contactmimic.motion.keyframes import CONTACT_DEPTH, ContactWindow, Key, MotionSpec, PlacedProp, Track
from contactmimic.motion.library.common import (
    FOOT_R,
    HAND_R,
    PELVIS_R,
    SOLE_X,
    SOLE_Y,
    STAND_Z,
    TOE_X,
    foot,
    pelvis,
    planted_feet,
    point,
    q,
    torso,
)

FACING = q(yaw=180.0)
"""A prop in front of the robot, turned to face it."""
SHIFT_Y = 0.11
"""The pelvis's shift (m) toward the stance foot (at y = SOLE_Y) before the other foot lifts, so that the
CoM, pulled back toward the lifted leg, stays over the one foot's narrow support (motion.balance)."""


def wipe_whiteboard() -> MotionSpec:
    board = PropCfg("whiteboard", width=1.0, height=0.55, board_height=0.8, thickness=0.03)
    x_board = 0.42
    hand_x = x_board - board.thickness / 2 - HAND_R + CONTACT_DEPTH  # the hand tip's sphere on the board
    cy, cz, r = -0.16, 0.95, 0.09
    loops, t0, t1 = 2, 2.2, 6.2
    n = 16 * loops
    circle = [
        (
            t0 + (t1 - t0) * i / n,
            hand_x,
            cy + r * math.sin(2 * math.pi * i / 16),
            cz + r * math.cos(2 * math.pi * i / 16),
        )
        for i in range(1, n + 1)
    ]
    keys = [Key(1.0, None), Key(1.6, (hand_x - 0.06, cy, cz + r)), Key(t0, (hand_x, cy, cz + r))]
    keys += [Key(t, (x, y, z), ease=False) for t, x, y, z in circle]
    keys += [Key(6.8, (hand_x - 0.06, cy, cz + r)), Key(7.8, None)]

    hand = Track("right_hand_tip", tuple(keys), position_cost=2.0, start=1.0)
    return MotionSpec(
        "wipe_whiteboard",
        "reaches the whiteboard with the right hand and wipes two circles on it",
        9.0,
        (PlacedProp(board, (Key(0.0, (x_board, 0.0, 0.0), FACING),)),),
        (*planted_feet(), pelvis((0.0, 0, 0, STAND_Z)), torso((0.0, 0, 0, 0, 5)), hand),
        contacts=(ContactWindow("right_wrist", "board", 2.1, 6.8),),
    )


def lean_against_table() -> MotionSpec:
    table = PropCfg("table", width=0.9, depth=0.5, height=0.72, thickness=0.05)
    edge_x = -0.12  # the table's front face, behind the robot
    x = edge_x + PELVIS_R - CONTACT_DEPTH
    return MotionSpec(
        "lean_against_table",
        "steps the hips back against a table's edge, leans there, stands free again",
        8.0,
        (PlacedProp(table, (Key(0.0, (edge_x - table.depth / 2, 0.0, 0.0)),)),),
        (
            *planted_feet(),
            pelvis(
                (0.5, 0, 0, STAND_Z),
                (2.0, x, 0, table.height - 0.035, -4),
                (5.5, x, 0, table.height - 0.035, -4),
                (5.8, x + 0.05, 0, table.height - 0.035, -2),
                (7.0, 0, 0, STAND_Z),
            ),
            torso((0.5, 0, 0, 0, 0), (2.0, 0, 0, 0, -6), (5.5, 0, 0, 0, -6), (7.0, 0, 0, 0, 0)),
        ),
        contacts=(ContactWindow("pelvis", "top", 1.8, 5.9),),
    )


def step_foot_on_chair() -> MotionSpec:
    chair = PropCfg("chair", width=0.5, depth=0.35, height=0.32, backrest_height=0.45, thickness=0.03)
    cx = 0.42  # seat x in [0.245, 0.595]
    on_seat = (0.34, -SOLE_Y, chair.height - CONTACT_DEPTH)
    return MotionSpec(
        "step_foot_on_chair",
        "puts the right foot up on the seat of a chair in front, holds, steps back down",
        8.0,
        (PlacedProp(chair, (Key(0.0, (cx, 0.0, 0.0), FACING),)),),
        (
            foot("left", (0.0, SOLE_X, SOLE_Y, 0.0)),
            foot(
                "right",
                (1.0, SOLE_X, -SOLE_Y, 0.0),
                (1.8, 0.15, -SOLE_Y, chair.height + 0.12),
                (2.6, *on_seat),
                (5.4, *on_seat),
                (6.3, 0.15, -SOLE_Y, chair.height + 0.12),
                (7.1, SOLE_X, -SOLE_Y, 0.0),
            ),
            pelvis(
                (0.3, 0, 0, STAND_Z),
                (1.0, 0.02, SHIFT_Y, STAND_Z - 0.02),
                (2.6, 0.03, SHIFT_Y, STAND_Z - 0.02, 5),
                (3.2, 0.08, 0.05, STAND_Z - 0.02, 5),
                (4.8, 0.08, 0.05, STAND_Z - 0.02, 5),
                (5.4, 0.02, SHIFT_Y, STAND_Z - 0.02),
                (7.1, 0.02, SHIFT_Y, STAND_Z - 0.02),
                (7.9, 0, 0, STAND_Z),
            ),
            torso((0.3, 0, 0, 0, 0), (2.6, 0, 0, 0, 10), (4.8, 0, 0, 0, 10), (7.5, 0, 0, 0, 0)),
        ),
        contacts=(ContactWindow("right_ankle", "seat", 2.5, 5.9),),
    )


def kick_chair() -> MotionSpec:
    chair = PropCfg(
        "chair", width=0.32, depth=0.32, height=0.4, backrest_height=0.4, thickness=0.03, mass=3.0, free=True
    )
    cx0, push = 0.50, 0.12
    leg_face = cx0 - chair.depth / 2  # front legs' face toward the robot
    strike_z = 0.12
    hit = leg_face - (TOE_X + FOOT_R) + CONTACT_DEPTH  # sole target that puts the toe into the leg
    y = -(chair.width / 2 - chair.thickness / 2)  # the right front leg's y
    keys = (
        (0.8, SOLE_X, -SOLE_Y, 0.0),
        (1.6, -0.10, -0.13, 0.10),
        (2.2, hit, y, strike_z),
        (2.6, hit + push, y, strike_z),
        (3.4, 0.05, -0.13, 0.10),
        (4.2, SOLE_X, -SOLE_Y, 0.0),
    )
    chair_keys = (
        Key(0.0, (cx0, 0.0, 0.0), FACING),
        Key(2.2, (cx0, 0.0, 0.0), FACING),
        Key(2.6, (cx0 + push, 0.0, 0.0), FACING),
    )
    return MotionSpec(
        "kick_chair",
        "swings the right foot and kicks a free chair's front leg, pushing it away",
        6.0,
        (PlacedProp(chair, chair_keys),),
        (
            foot("left", (0.0, SOLE_X, SOLE_Y, 0.0)),
            foot("right", *keys),
            pelvis(
                (0.4, 0, 0, STAND_Z),
                (1.0, 0.0, SHIFT_Y, STAND_Z - 0.02),
                (2.2, 0.03, SHIFT_Y, STAND_Z - 0.03, 0),
                (4.2, 0.0, SHIFT_Y, STAND_Z - 0.02),
                (5.2, 0, 0, STAND_Z),
            ),
            torso((0.4, 0, 0, 0, 0), (2.2, 0, 0, 0, -5), (4.6, 0, 0, 0, 0)),
        ),
        contacts=(ContactWindow("right_ankle", "legs", 2.0, 3.0),),
        balance=False,
    )  # single support: held by the spec (the pelvis over the stance foot), not the balance IK


def pick_up_box() -> MotionSpec:
    table = PropCfg("table", width=0.7, depth=0.5, height=0.5, thickness=0.04)
    box = PropCfg("box", width=0.3, depth=0.22, height=0.22, mass=2.0, free=True)
    bx, lift = 0.30, 0.18
    side = box.width / 2 + HAND_R - CONTACT_DEPTH
    z0 = table.height + box.height / 2

    def hand(sign: float) -> object:
        return point(
            f"{'left' if sign > 0 else 'right'}_hand",
            (1.6, bx - 0.02, sign * (side + 0.08), z0 + 0.06),
            (2.4, bx, sign * side, z0),
            (3.0, bx, sign * side, z0),
            (4.0, bx - 0.03, sign * side, z0 + lift),
            (5.0, bx - 0.03, sign * side, z0 + lift),
            (6.0, bx, sign * side, z0),
            (6.6, bx - 0.02, sign * (side + 0.08), z0 + 0.06),
            (7.6, None, None, None),
            start=0.8,
            cost=3.0,
        )

    box_keys = (
        Key(0.0, (bx, 0.0, table.height)),
        Key(3.0, (bx, 0.0, table.height)),
        Key(4.0, (bx - 0.03, 0.0, table.height + lift)),
        Key(5.0, (bx - 0.03, 0.0, table.height + lift)),
        Key(6.0, (bx, 0.0, table.height)),
    )
    return MotionSpec(
        "pick_up_box",
        "grips a box on a table between both hands, lifts it, puts it back",
        8.0,
        (PlacedProp(table, (Key(0.0, (0.42, 0.0, 0.0)),)), PlacedProp(box, box_keys)),
        (
            *planted_feet(),
            pelvis(
                (0.5, 0, 0, STAND_Z),
                (2.0, -0.03, 0, STAND_Z - 0.06, 10),
                (6.4, -0.03, 0, STAND_Z - 0.06, 10),
                (7.6, 0, 0, STAND_Z),
            ),
            torso(
                (0.5, 0, 0, 0, 0),
                (2.0, 0, 0, 0, 30),
                (3.0, 0, 0, 0, 30),
                (4.0, 0, 0, 0, 15),
                (5.0, 0, 0, 0, 15),
                (6.0, 0, 0, 0, 30),
                (7.6, 0, 0, 0, 0),
            ),
            hand(1.0),
            hand(-1.0),
        ),
        contacts=(ContactWindow("left_wrist", "box/box", 2.1, 6.5), ContactWindow("right_wrist", "box/box", 2.1, 6.5)),
    )
