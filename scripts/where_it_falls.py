"""Where and how a G1 policy's episodes end: per episode, the time it ended (or ran out) and, over its
last 0.2 s, the tracked body furthest below or above its reference in height (and, at the last step, the
pelvis's and the ankles'), from the original
clip's keypoints with the command on (clean observations). The training logs say which termination
fired (``Episode_Termination/end_effector``); this says which body and where in the clip, which is
what a lever against it needs (the single-support motions end at the lift:
docs/results/contact_step_foot_on_chair/). Heights are world z against the reference's world z, a
proxy for the termination's anchor-relative test. Prints one JSON object.

    .venv/bin/python scripts/where_it_falls.py RUN_DIR/model_N.pt [--episodes 8] [--start still]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.eval.contact_eval import condition_env, record_episodes
from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

LAST_S = 0.2


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--start", default="still", choices=("still", "kicked"))
    args = parser.parse_args()
    try:  # a missing or foreign checkpoint: one line, not a traceback
        _, env, actor = condition_env(
            args.checkpoint, "original-on", episodes=args.episodes, num_threads=1, start=args.start
        )
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    logs = record_episodes(env, lambda obs: actor(obs), seed=1000)
    dt = env.step_dt
    tail = max(1, round(LAST_S / dt))
    episodes = []
    for log in logs:
        dz_tb = log.body_pos[-tail:, :, 2] - log.reference_pos[-tail:, :, 2]  # (T, B) m, + above the reference
        worst = int(np.argmax(np.abs(dz_tb).max(axis=0)))
        step = int(np.argmax(np.abs(dz_tb[:, worst])))
        episodes.append(
            {
                "ended_s": round(len(log.body_pos) * dt, 2),
                "fell": log.terminated,
                "body": TRACKED_BODIES[worst],
                "height_error_m": round(float(dz_tb[step, worst]), 3),
                "pelvis_height_error_m": round(float(dz_tb[-1, TRACKED_BODIES.index("pelvis")]), 3),
                "ankles_height_error_m": [
                    round(float(dz_tb[-1, TRACKED_BODIES.index(b)]), 3)
                    for b in ("left_ankle_roll_link", "right_ankle_roll_link")
                ],
            }
        )
    print(json.dumps({"checkpoint": args.checkpoint, "start": args.start, "episodes": episodes}))
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
