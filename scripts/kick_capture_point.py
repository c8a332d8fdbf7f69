"""Could the body have stood through each kick without a step? The linear-inverted-pendulum capture
point of each episode's start (``scripts/where_it_falls.py``'s ``kick``) against the feet's support at
the clip's first frame: the CoM's floor projection plus the kick's horizontal velocity over
omega0 = sqrt(g / z_com). A capture point inside the soles' hull means ankle torque alone can stop the
body (a step is not needed); the hip can stop some a few centimetres outside. The kick's root velocity
stands for the CoM's (the angular kick's share is left out: it does not separate falls from the rest in
docs/results/lead_in/). Prints one JSON object: falls per margin bin.

    .venv/bin/python scripts/kick_capture_point.py FALLS.json --motion lean_on_backrest_1 [--early-s 1.6]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError

BINS_M = (-1.0, -0.05, 0.0, 0.05, 1.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("falls", help="a where_it_falls.py JSON file (episodes with their kicks)")
    parser.add_argument("--motion", required=True)
    parser.add_argument("--early-s", type=float, default=1.6, help="a fall before this is the kick's")
    args = parser.parse_args()
    from contactmimic.assets.g1.robot import ROOT_JOINT, g1_spec
    from contactmimic.motion.balance import distance_to, feet_support
    from contactmimic.motion.kinematics import posed_frames
    from contactmimic.motion.library import library_clip

    try:
        clip = library_clip(args.motion)
        episodes = json.loads(Path(args.falls).read_text())["episodes"]
        if not episodes or "kick" not in episodes[0]:
            raise ConfigError(f"{args.falls} has no episode kicks; write it with scripts/where_it_falls.py.")
    except (ConfigError, OSError, KeyError, json.JSONDecodeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    model = g1_spec().compile()
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    _, data = next(iter(posed_frames(model, clip)))
    com, support = data.subtree_com[root_body].copy(), feet_support(model, data)
    omega0 = float(np.sqrt(9.81 / com[2]))
    outside = distance_to(support)
    fell = np.array([e["fell"] for e in episodes])
    early = fell & (np.array([e["ended_s"] for e in episodes]) < args.early_s)
    margin = np.array([outside(com[:2] + np.array(e["kick"]["lin_vel_w"][:2]) / omega0) for e in episodes])
    bins = []
    for lo, hi in itertools.pairwise(BINS_M):
        k = (margin >= lo) & (margin < hi)
        counts = {"episodes": int(k.sum()), "early_falls": int(early[k].sum()), "falls": int(fell[k].sum())}
        bins.append({"margin_m": [lo, hi], **counts})
    out = {
        "falls": args.falls,
        "motion": args.motion,
        "com_m": [round(float(c), 3) for c in com],
        "omega0_per_s": round(omega0, 2),
        "com_inside_m": round(-outside(com[:2]), 3),
        "support_x_m": [round(float(support[:, 0].min()), 3), round(float(support[:, 0].max()), 3)],
        "support_y_m": [round(float(support[:, 1].min()), 3), round(float(support[:, 1].max()), 3)],
        "by_capture_margin": bins,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
