"""The 12 logical contact bodies of CONTACTMimic and the G1 links each one merges (OR).

Links without collision geoms in the G1 table (the hip pitch and yaw links, the shoulder links
other than roll, the wrist roll and pitch links) are listed too: contact sensors on them simply
never fire, and the mapping stays right if a model with more geoms is used.
"""

from __future__ import annotations

CONTACT_BODIES: dict[str, tuple[str, ...]] = {
    "pelvis": ("pelvis",),
    "torso": ("torso_link", "waist_yaw_link", "waist_roll_link"),
    **{
        f"{side}_hip": (f"{side}_hip_pitch_link", f"{side}_hip_roll_link", f"{side}_hip_yaw_link")
        for side in ("left", "right")
    },
    **{f"{side}_knee": (f"{side}_knee_link",) for side in ("left", "right")},
    **{f"{side}_ankle": (f"{side}_ankle_pitch_link", f"{side}_ankle_roll_link") for side in ("left", "right")},
    **{
        f"{side}_shoulder": (f"{side}_shoulder_pitch_link", f"{side}_shoulder_roll_link", f"{side}_shoulder_yaw_link")
        for side in ("left", "right")
    },
    **{
        f"{side}_wrist": (
            f"{side}_elbow_link",
            f"{side}_wrist_roll_link",
            f"{side}_wrist_pitch_link",
            f"{side}_wrist_yaw_link",
        )
        for side in ("left", "right")
    },
}
"""Logical body -> G1 links, in a fixed order (the B axis of every label map)."""

CONTACT_FRAME_LINKS: dict[str, str] = {
    "pelvis": "pelvis",
    "torso": "torso_link",
    **{
        f"{side}_{body}": f"{side}_{link}"
        for side in ("left", "right")
        for body, link in (
            ("hip", "hip_roll_link"),
            ("knee", "knee_link"),
            ("ankle", "ankle_roll_link"),
            ("shoulder", "shoulder_roll_link"),
            ("wrist", "wrist_yaw_link"),
        )
    },
}
"""Logical body -> the link whose frame carries its contact points (one of the tracked bodies, so
the env already reads its pose every step)."""
