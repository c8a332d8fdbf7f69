"""Which (body, part) pairs a policy touches: the pairs most in contact, as the share of steps, for the
original clip's keypoints with the command on and off (the evaluation protocol's env, clean
observations). What ``eval-contact``'s "other pairs" column adds up, split by pair: a torso on the
backrest, a hand on the seat. Prints one JSON object per condition; ``--out`` writes both.

    .venv/bin/python scripts/contact_pairs.py sit_and_squat --episodes 8 --start still --top 6
    .venv/bin/python scripts/contact_pairs.py RUN_DIR/model_N.pt --out runs/pairs.json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

CONDITIONS = ("original-on", "original-off")


def pair_shares(policy: str, condition: str, *, episodes: int, start: str, top: int) -> dict[str, float]:
    """The ``top`` pairs by their share of the recorded steps in contact, largest first."""
    from contactmimic.eval.contact_eval import condition_env, record_episodes

    _, env, actor = condition_env(policy, condition, episodes=episodes, num_threads=1, start=start)
    try:
        logs = record_episodes(env, lambda obs: actor(obs), seed=1000)
        bodies, parts = list(env.contact_sensor.spec.bodies), list(env.contact_sensor.spec.parts)
    finally:
        env.close()
    share_bp = np.concatenate([log.measured for log in logs]).mean(axis=0)  # (bodies, parts) over every step
    order = np.argsort(-share_bp.ravel(), kind="stable")[:top]
    return {
        f"{bodies[i // share_bp.shape[1]]}/{parts[i % share_bp.shape[1]]}": round(float(share_bp.ravel()[i]), 2)
        for i in order
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="an ONNX file, a torch checkpoint (model_<N>.pt) or a shipped name")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--start", default="still")
    parser.add_argument("--top", type=int, default=6)
    parser.add_argument("--out", help="write {condition: pairs} as JSON here")
    args = parser.parse_args()
    from contactmimic.errors import ConfigError
    from contactmimic.policies import resolve_policy
    from contactmimic.tasks.humanoid.config import START_NOISE

    try:
        policy = resolve_policy(args.policy)
        if args.start not in START_NOISE:
            raise ConfigError(f"unknown start {args.start!r}; valid: {sorted(START_NOISE)}.")
        if args.episodes < 1 or args.top < 1:
            raise ConfigError(f"--episodes and --top must be >= 1, got {args.episodes} and {args.top}.")
    except ConfigError as err:
        print(f"contact_pairs.py: {err}", file=sys.stderr)
        return 2
    result = {"policy": str(policy), "start": args.start, "episodes": args.episodes}
    for condition in CONDITIONS:
        pairs = pair_shares(str(policy), condition, episodes=args.episodes, start=args.start, top=args.top)
        result[condition] = pairs
        print(json.dumps({"condition": condition, "steps_in_contact": pairs}), flush=True)
    if args.out:
        from contactmimic.atomic import write_json

        write_json(result, args.out, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
