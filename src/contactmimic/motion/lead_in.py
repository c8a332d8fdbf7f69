"""A clip's standing lead-in: its first frame held for a while before it moves; and the first frame
alone, held, as a standing task.

Why: the tracking policies' falls sit in the clip's first two seconds on every learned motion
(``docs/results/kicked_falls/``), where the episode starts with the training's kick (the root pushed at
up to 0.5 m/s) and the seated clips begin to lower at 0.5 s. Holding the first frame separates the two
causes: a fall that moves later with the hold is the motion's, one that stays where it was is the
kick's. Measured on lean on backrest I (``docs/results/lead_in/``) the early falls are the kick's, so
the lead-in is a diagnostic there, not a remedy; ``standing_clip`` trains the kick's recovery alone.
The clips are authored at rest (every library clip's first-frame velocities are zero to 1e-12), so the
held frames carry zero velocity and the clip runs on from its first frame as before.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from contactmimic.errors import check
from contactmimic.motion.clip import MotionClip

HELD = (
    "root_pos",
    "root_quat",
    "joint_pos",
    "body_pos_w",
    "body_quat_w",
    "object_pos_w",
    "object_quat_w",
    "contact_labels",
    "contact_points_w",
    "contact_points_b",
)
"""The arrays whose first frame is repeated; the velocities of the held frames are zero."""
STILL = ("joint_vel", "body_lin_vel_w", "body_ang_vel_w")


def with_lead_in(clip: MotionClip, seconds: float) -> MotionClip:
    """``clip`` with its first frame held ``seconds`` (rounded to whole frames) before it moves:
    ``round(seconds * fps)`` frames more, the originals shifted by as many."""
    check(seconds >= 0, f"lead-in must be >= 0 s, got {seconds}.")
    frames = round(seconds * clip.fps)
    if frames == 0:
        return clip
    changes = {}
    for name in HELD:
        value = getattr(clip, name)
        if value.shape[0] == clip.num_frames:  # empty optional arrays (no objects, no points) stay empty
            changes[name] = np.concatenate([np.repeat(value[:1], frames, axis=0), value])
    for name in STILL:
        value = getattr(clip, name)
        changes[name] = np.concatenate([np.zeros((frames, *value.shape[1:]), dtype=value.dtype), value])
    source = f"{clip.source}; its first frame held {frames / clip.fps:g} s (motion.lead_in)"
    return replace(clip, **changes, source=source).validate()


def standing_clip(clip: MotionClip, seconds: float) -> MotionClip:
    """``clip``'s first frame alone, held ``seconds``: the posture the motion starts from, as a clip
    of its own (``stand_s``), to measure how long a policy takes to learn to stand through the kicked
    start apart from the motion that follows it."""
    check(seconds >= 1 / clip.fps, f"a standing clip must last at least one frame's time, got {seconds} s.")
    first = {
        name: getattr(clip, name)[:1] for name in (*HELD, *STILL) if getattr(clip, name).shape[0] == clip.num_frames
    }
    one = replace(clip, **first)
    held = with_lead_in(one, seconds)  # the first frame, then round(seconds * fps) frames more
    return replace(held, source=f"{clip.source}; its first frame alone, held {held.duration:g} s (motion.lead_in)")


def held_clip(make_clip, seconds: float) -> MotionClip:
    """``with_lead_in(make_clip(), seconds)``: a picklable clip factory for the task configs."""
    return with_lead_in(make_clip(), seconds)


def stood_clip(make_clip, seconds: float) -> MotionClip:
    """``standing_clip(make_clip(), seconds)``: a picklable clip factory for the task configs."""
    return standing_clip(make_clip(), seconds)
