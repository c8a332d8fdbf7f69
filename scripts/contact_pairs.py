"""Which (body, part) pairs a policy touches: the pairs most in contact, as the share of steps, for the
original clip's keypoints with the command on and off (clean observations). What ``eval-contact``'s
"other pairs" column adds up, split by pair: a torso on the backrest, a hand on the seat. Prints one
JSON object per condition.

    .venv/bin/python scripts/contact_pairs.py RUN_DIR/model_N.pt [--episodes 8] [--start still] [--top 6]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from contactmimic.envs.env import ContactEnv
from contactmimic.eval.contact_eval import CLEAN_OBSERVATIONS, record_episodes, trained_task
from contactmimic.motion.augment import AugmentCfg
from contactmimic.registry import make_env_cfg
from contactmimic.rl.runner import actor_from_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--start", default="still", choices=("still", "kicked"))
    parser.add_argument("--top", type=int, default=6)
    args = parser.parse_args()
    task, trained = trained_task(args.checkpoint)
    for condition in ("original-on", "original-off"):
        overrides = trained | {"start_noise": args.start, "randomize": False} | CLEAN_OBSERVATIONS
        env = ContactEnv(make_env_cfg(task, num_envs=args.episodes, num_threads=1, **overrides,
                                      augment=AugmentCfg(condition=condition)))
        actor = actor_from_checkpoint(args.checkpoint, env)
        logs = record_episodes(env, lambda obs, actor=actor: actor(obs), seed=1000)
        bodies, parts = list(env.contact_sensor.spec.bodies), list(env.contact_sensor.spec.parts)
        share = np.concatenate([log.measured for log in logs]).mean(axis=0)  # (B, P) over every step
        order = np.argsort(-share.ravel())[:args.top]
        pairs = {f"{bodies[i // share.shape[1]]}/{parts[i % share.shape[1]]}": round(float(share.ravel()[i]), 2)
                 for i in order}
        print(json.dumps({"condition": condition, "steps_in_contact": pairs}), flush=True)
        env.close()


if __name__ == "__main__":
    main()
