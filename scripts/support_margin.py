"""How far inside its support each library motion keeps its centre of mass: the quasi-static margin
(``motion.balance.com_margin``, the labelled prop contacts counted as support) per frame, summarized as
the share of frames held within ``--near`` m of the support's edge (or outside it) and the longest such
stretch. The authoring check passes a clip whose CoM stays within ``balance.TOLERANCE`` of the support;
a posture held a centimetre or two inside the heels passes it and tips over at the first push, which is
where sit and squat's policies lean on the backrest (docs/results/tracking_recipe/, twelfth round).
Prints one JSON object per motion.

    .venv/bin/python scripts/support_margin.py [--motions NAME ...] [--near 0.05] [--set balance_lead_s=0.4 ...]
        [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from contactmimic.atomic import write_json
from contactmimic.errors import ConfigError
from contactmimic.motion.balance import com_margin, longest_run
from contactmimic.motion.library import MOTIONS, library_clip

OPTIONS = {"balance_lead_s": float, "balance_margin": float}
"""The ``library_clip`` options ``--set`` may give (the task overrides that change the clip)."""


def parse_options(pairs: list[str]) -> dict:
    options = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or key not in OPTIONS:
            raise ConfigError(f"--set {pair!r}: give KEY=VALUE with KEY one of {sorted(OPTIONS)}.")
        try:
            options[key] = OPTIONS[key](value)
        except ValueError:
            raise ConfigError(f"--set {pair!r}: {key} takes a number.") from None
    return options


def summary(margin_t: np.ndarray, fps: float, near: float) -> dict:
    """``margin_t`` (T,) m, positive outside the support: the frames held within ``near`` of its edge."""
    edge = margin_t > -near
    return {
        "min_inside_m": round(float(-margin_t.max()), 3),
        "frames_near_edge": round(float(edge.mean()), 3),
        "longest_near_edge_s": round(longest_run(edge) / fps, 2),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="*", default=sorted(MOTIONS))
    parser.add_argument("--near", type=float, default=0.05, help="m from the support's edge")
    parser.add_argument("--set", nargs="*", default=[], dest="options")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    try:
        unknown = [m for m in args.motions if m not in MOTIONS]
        if unknown:
            raise ConfigError(f"unknown motion(s) {unknown}; the library has {sorted(MOTIONS)}.")
        if args.near <= 0:
            raise ConfigError(f"--near must be > 0 m, got {args.near}.")
        options = parse_options(args.options)
        report = {}
        for name in args.motions:
            clip = library_clip(name, **options)
            fps = (clip.num_frames - 1) / clip.duration
            report[name] = summary(com_margin(clip, props=True), fps, args.near)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result = {"near_m": args.near, "options": options, "motions": report}
    if args.out:
        write_json(result, args.out)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
