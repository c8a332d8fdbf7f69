"""The ten evaluation motions of CONTACTMimic, as motion specifications the framework solves itself
(``motion.authoring``): the study's motions come from HUMOTO, which is gated and cannot ship.

``MOTIONS[name]()`` returns a spec; ``contactmimic motion author NAME`` (or ``--all``) writes the
clip and its inflated-geometry variant.
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from contactmimic.errors import check, unknown_name
from contactmimic.motion.keyframes import MotionSpec
from contactmimic.motion.library import seated, standing

log = logging.getLogger(__name__)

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


@functools.cache
def library_clip(
    name: str,
    inflated: bool = False,
    on_feet: bool = False,
    balance_lead_s: float = 0.0,
    balance_margin: float | None = None,
    balance_from_s: float | None = None,
):
    """The authored clip of a library motion (or its inflated-geometry variant; ``on_feet``: balanced
    on the feet alone, ``authoring.author_inflated``), solved once per process and kept on disk
    between processes (``motion.clip_cache``). ``balance_lead_s`` > 0 plans the CoM that far ahead of
    each change of support (``motion.anticipation``); 0 balances frame by frame, as every committed
    study was trained. ``balance_margin`` (m, with ``balance_lead_s`` > 0) plans it that far inside
    the support instead of ``authoring.BALANCE_MARGIN``: a squat held a centimetre or two from the
    heels is balanced on paper and tips over at the first push. ``balance_from_s`` (s, with
    ``balance_lead_s`` > 0) plans only from that time on, the clip before it as registered: the later
    posture moved inside, the earlier changes of support left as they were timed."""
    from contactmimic.motion.authoring import BALANCE_MARGIN, author, author_inflated
    from contactmimic.motion.clip_cache import cached_clip

    check(balance_lead_s >= 0, f"library_clip: balance_lead_s must be >= 0 s, got {balance_lead_s}.")
    check(
        balance_margin is None or balance_lead_s > 0,
        "library_clip: balance_margin applies to a planned balance only (give balance_lead_s > 0 too).",
    )
    check(
        balance_from_s is None or balance_lead_s > 0,
        "library_clip: balance_from_s applies to a planned balance only (give balance_lead_s > 0 too).",
    )
    spec = motion_spec(name)
    com_margin = BALANCE_MARGIN if balance_margin is None else balance_margin
    lead = f"_lead{balance_lead_s:g}" if balance_lead_s else ""
    lead += f"_margin{balance_margin:g}" if balance_margin is not None else ""
    lead += f"_from{balance_from_s:g}" if balance_from_s is not None else ""
    from_s = 0.0 if balance_from_s is None else balance_from_s
    plan = {"balance_lead_s": balance_lead_s} if balance_lead_s else {}  # the original's own cache entry
    if balance_margin is not None:
        plan["balance_margin"] = balance_margin
    if balance_from_s is not None:
        plan["balance_from_s"] = balance_from_s
    if not inflated:
        check(not on_feet, "library_clip: on_feet applies to the inflated variant only (inflated=True).")
        return cached_clip(
            f"{name}{lead}",
            lambda: author(spec, lead_s=balance_lead_s, com_margin=com_margin, plan_from_s=from_s),
        )

    def solve():
        original = library_clip(name, **plan)
        return author_inflated(
            spec, original=original, on_feet=on_feet, lead_s=balance_lead_s, com_margin=com_margin, plan_from_s=from_s
        )

    return cached_clip(f"{name}_inflated{'_on_feet' if on_feet else ''}{lead}", solve)


def author_library(names: list[str], out: str | Path, *, inflated: bool = True) -> dict:
    """Author ``names`` into ``out`` (``NAME.npz``, ``NAME_inflated.npz``); per motion, its checks
    and wall time. Each file is written atomically (``MotionClip.save``)."""
    from contactmimic.motion.balance import TOLERANCE, com_margin
    from contactmimic.motion.checks import check_clip, max_joint_speed, sensor_labels

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = {}
    for name in names:
        spec = motion_spec(name)
        start = time.perf_counter()
        clip = library_clip(name)  # authored once per process, shared with the tasks
        entry = {"frames": clip.num_frames, "duration_s": clip.duration, **check_clip(clip, spec).as_dict()}
        clip.save(out / f"{name}.npz")
        if inflated:
            variant = library_clip(name, inflated=True)
            dist = np.linalg.norm(variant.body_pos_w - clip.body_pos_w, axis=-1)
            # can the feet alone hold it (the posture a command of "off" asks for)?
            outside_feet = float((com_margin(variant, props=False) > TOLERANCE).mean())
            entry["inflated"] = {
                "mean_keypoint_distance_m": float(dist.mean()),
                "frames_without_contact": float(1.0 - sensor_labels(variant).any(axis=(1, 2)).mean()),
                "labels_on_frames": float(variant.contact_labels.any(axis=(1, 2)).mean()),
                "max_joint_speed_rad_s": max_joint_speed(variant),
                "com_outside_feet_frames": outside_feet,
            }
            variant.save(out / f"{name}_inflated.npz")
        entry["seconds"] = round(time.perf_counter() - start, 2)
        log.info("authored %s: %s", name, entry)
        report[name] = entry
    return report
