"""Where and how a G1 policy's episodes end: per episode, the time it ended (or ran out) and, over its
last 0.2 s, the tracked body furthest below or above its reference in height (and, at the last step, the
pelvis's and the ankles'), from the original
clip's keypoints with the command on (clean observations). The training logs say which termination
fired (``Episode_Termination/end_effector``); this says which body and where in the clip, which is
what a lever against it needs (the single-support motions end at the lift:
docs/results/contact_step_foot_on_chair/). Heights are world z against the reference's world z, a
proxy for the termination's anchor-relative test. Per episode also the start's kick: the root's
velocity, body-frame angular velocity and tilt right after the reset (the start noise drawn on top of
the clip's first frame, which is at rest), so falls can be read against what started them.
``--lead-in-s`` holds the clip's first frame that long before it moves (``motion.lead_in``): whether a
fall comes from the kick itself or from the motion starting under it. Prints one JSON object.

    .venv/bin/python scripts/where_it_falls.py RUN_DIR/model_N.pt [--episodes 8] [--start still] [--lead-in-s 1.5]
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
    parser.add_argument("--lead-in-s", type=float, default=None, help="hold the clip's first frame this long (s)")
    args = parser.parse_args()
    try:  # a missing or foreign checkpoint: one line, not a traceback
        _, env, actor = condition_env(
            args.checkpoint,
            "original-on",
            episodes=args.episodes,
            num_threads=1,
            start=args.start,
            lead_in_s=args.lead_in_s,
        )
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    kicks = []
    reset = env.reset

    def reset_and_read():  # the start state, before the first step: record_episodes resets once
        obs = reset()
        kicks.append((env.sim.qpos[:, 3:7].clone().numpy(), env.sim.qvel[:, :6].clone().numpy()))
        return obs

    env.reset = reset_and_read
    logs = record_episodes(env, lambda obs: actor(obs), seed=1000)
    root_quat_wxyz, root_twist = kicks[0]
    dt = env.step_dt
    tail = max(1, round(LAST_S / dt))
    episodes = []
    for i, log in enumerate(logs):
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
                "kick": _kick(root_quat_wxyz[i], root_twist[i]),
            }
        )
    print(json.dumps({"checkpoint": args.checkpoint, "start": args.start, "episodes": episodes}))
    env.close()
    return 0


def _kick(quat_wxyz: np.ndarray, twist: np.ndarray) -> dict:
    """The start's root motion: world-frame velocity (m/s), body-frame angular velocity (rad/s) and
    the tilt of the body's z from the world's (degrees)."""
    _, x, y, _ = quat_wxyz
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0)))
    return {
        "lin_vel_w": [round(float(v), 3) for v in twist[:3]],
        "ang_vel_b": [round(float(v), 3) for v in twist[3:]],
        "tilt_deg": round(float(tilt), 2),
    }


if __name__ == "__main__":
    sys.exit(main())
