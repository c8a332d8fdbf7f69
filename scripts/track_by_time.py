"""Where in the clip a G1 policy leaves its reference: per time bin, how many episodes are still alive,
one tracked body's height (the reference's and the policy's, their mean difference) and the share of
alive steps in which each (body, part) pair touches. ``where_it_falls.py`` says how episodes end; this
says what the policy does before that, e.g. a squat it never rises from, held against a backrest the
clip never touches (docs/results/tracking_recipe/, twelfth round). Prints one JSON object.

    .venv/bin/python scripts/track_by_time.py RUN_DIR/model_N.pt [--start still] [--condition original-on]
        [--body pelvis] [--episodes 16] [--bin-s 0.5] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from contactmimic.atomic import write_json
from contactmimic.errors import ConfigError
from contactmimic.eval.contact_eval import condition_env, record_episodes
from contactmimic.motion.augment import CONDITIONS
from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

MIN_SHARE = 0.05
"""Pairs touched in fewer alive steps of a bin than this are left out of its row."""


def by_time(logs, dt: float, body: int, bin_s: float, bodies: list[str], parts: list[str]) -> list[dict]:
    """One row per ``bin_s`` window of the clip over ``logs`` (``contact_eval.EpisodeLog``)."""
    duration = max(len(log.body_pos) for log in logs) * dt
    rows = []
    for lo in np.arange(0.0, duration, bin_s):
        ref_z, pol_z, touch = [], [], []
        for log in logs:
            t = np.arange(len(log.body_pos)) * dt
            alive = (t >= lo) & (t < lo + bin_s)
            if alive.any():
                ref_z.append(log.reference_pos[alive, body, 2])
                pol_z.append(log.body_pos[alive, body, 2])
                touch.append(log.measured[alive])  # (t, B, P) bool
        if not ref_z:
            break
        ref, pol = np.concatenate(ref_z), np.concatenate(pol_z)
        share_bp = np.concatenate(touch).mean(axis=0)
        rows.append(
            {
                "t_s": round(float(lo), 3),
                "alive": len(ref_z),
                "reference_z_m": round(float(ref.mean()), 3),
                "policy_z_m": round(float(pol.mean()), 3),
                "height_error_m": round(float((pol - ref).mean()), 3),
                "touching": {
                    f"{bodies[b]}-{parts[p]}": round(float(share_bp[b, p]), 2)
                    for b, p in zip(*np.nonzero(share_bp >= MIN_SHARE), strict=True)
                },
            }
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--start", default="still", choices=("still", "kicked"))
    parser.add_argument("--condition", default="original-on", choices=CONDITIONS)
    parser.add_argument("--body", default="pelvis", choices=TRACKED_BODIES)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--bin-s", type=float, default=0.5)
    parser.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    args = parser.parse_args()
    if args.episodes < 1 or args.bin_s <= 0:
        print("error: --episodes must be >= 1 and --bin-s > 0.", file=sys.stderr)
        return 2
    try:  # a missing or foreign checkpoint: one line, not a traceback
        _, env, actor = condition_env(
            args.checkpoint, args.condition, episodes=args.episodes, num_threads=1, start=args.start
        )
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    logs = record_episodes(env, lambda obs: actor(obs), seed=1000)
    spec = env.contact_sensor.spec
    result = {
        "checkpoint": args.checkpoint,
        "start": args.start,
        "condition": args.condition,
        "body": args.body,
        "episodes": len(logs),
        "terminated": round(float(np.mean([log.terminated for log in logs])), 3),
        "rows": by_time(
            logs, env.step_dt, TRACKED_BODIES.index(args.body), args.bin_s, list(spec.bodies), list(spec.parts)
        ),
    }
    env.close()
    if args.out:
        write_json(result, args.out)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
