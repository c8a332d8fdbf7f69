"""Can the feet alone hold each library motion's posture? The quasi-static test of a contact command
of "off" (``motion.balance.com_margin(props=False)``).

A policy told "off" on a seated motion keeps the clip's keypoints (or its inflated variant's, a few
centimetres clear of the seat) and must not touch the prop. If the robot's centre of mass then lies
behind its heels, no controller can hold that posture without the seat: the off condition is not a
skill the policy failed to learn but one the clip does not allow. Prints one JSON object per motion:
the share of frames whose CoM projection is more than ``balance.TOLERANCE`` outside the feet's
support, the largest distance outside (m), and the longest such stretch (s), for the original clip
and for its inflated variant.

    .venv/bin/python scripts/off_feasibility.py [--motions NAME ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from contactmimic.atomic import write_json
from contactmimic.errors import ConfigError
from contactmimic.motion.balance import TOLERANCE, com_margin, longest_run
from contactmimic.motion.library import MOTIONS, library_clip, motion_spec


def feet_only_support(clip) -> dict:
    margin = com_margin(clip, props=False)
    outside = margin > TOLERANCE
    return {"frames_outside": round(float(outside.mean()), 3), "max_outside_m": round(float(margin.max()), 3),
            "longest_outside_s": round(longest_run(outside) / clip.fps, 2)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS), metavar="NAME")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as one JSON file")
    args = parser.parse_args(argv)
    rows = {}
    try:
        for name in args.motions:
            motion_spec(name)  # an unknown name: one line naming the valid ones
            original = library_clip(name)
            rows[name] = {"prop_contact_frames": round(float(original.contact_labels.any(axis=(1, 2)).mean()), 3),
                          "original": feet_only_support(original),
                          "inflated": feet_only_support(library_clip(name, inflated=True))}
            print(json.dumps({"motion": name} | rows[name]), flush=True)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.out is not None:
        write_json(rows, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
