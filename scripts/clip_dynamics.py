"""Can a body follow the clip's motion, not only hold its poses? Per library motion, from the
required centre of pressure (``motion.balance.required_cop``: MuJoCo's inverse dynamics of the clip,
the zero-moment point of its motion): the share of feet-only frames whose CoP lies more than 2 cm
outside the soles, the largest distance outside and when; the frames with a hinge at the authoring
IK's speed bound (``authoring.MAX_JOINT_SPEED``); the largest horizontal root acceleration. One JSON
object per motion and balance setting: ``--balance-lead-s 0 0.4`` compares the per-frame balance
(0, how every committed study was trained) with the CoM planned 0.4 s ahead (``motion.anticipation``).

    .venv/bin/python scripts/clip_dynamics.py --motions step_foot_on_chair kick_chair --balance-lead-s 0 0.4
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.motion.authoring import MAX_JOINT_SPEED
from contactmimic.motion.balance import cop_margin
from contactmimic.motion.library import MOTIONS, library_clip, motion_spec

OUTSIDE_M = 0.02
"""A required CoP this far (m) outside the soles counts: the support polygon is built about 1 cm
inside the feet's true outline (``balance.TOLERANCE``), and the finite differences add about as much."""


def dynamics_row(clip) -> dict:
    margin = cop_margin(clip)
    feet_only = np.isfinite(margin)
    outside = feet_only & (np.nan_to_num(margin, nan=-1.0) > OUTSIDE_M)
    dt = 1.0 / clip.fps
    speed = np.abs(np.gradient(clip.joint_pos, dt, axis=0)).max(axis=1)
    accel = np.linalg.norm(np.gradient(np.gradient(clip.root_pos[:, :2], dt, axis=0), dt, axis=0), axis=1)
    worst = int(np.nanargmax(margin)) if feet_only.any() else -1
    return {"feet_only_frames": int(feet_only.sum()),
            "cop_outside_share": round(float(outside.sum() / max(1, feet_only.sum())), 3),
            "cop_max_outside_m": round(float(np.nanmax(margin)), 3) if feet_only.any() else None,
            "cop_max_outside_at_s": round(worst * dt, 2) if worst >= 0 else None,
            "frames_at_speed_bound": int((speed >= 0.95 * MAX_JOINT_SPEED).sum()),
            "root_accel_max_m_s2": round(float(accel.max()), 2)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS), metavar="NAME")
    parser.add_argument("--balance-lead-s", nargs="+", type=float, default=[0.0], metavar="S")
    args = parser.parse_args(argv)
    try:
        for name in args.motions:
            motion_spec(name)  # an unknown name: one line naming the valid ones
            for lead in args.balance_lead_s:
                clip = library_clip(name, balance_lead_s=lead) if lead else library_clip(name)
                print(json.dumps({"motion": name, "balance_lead_s": lead} | dynamics_row(clip)), flush=True)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
