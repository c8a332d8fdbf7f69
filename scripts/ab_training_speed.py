"""A training's own env steps per second, A/B in one run: the tracking task's PPO iterations with
sensors computed at every physics substep (MuJoCo's default, before 2026-12-19) against only at
the last (the CPU backend's default since), interleaved over rounds; one JSON object with the
medians, their ratio and each iteration's split into collection and update (``bench.train``).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/ab_training_speed.py --task motion-wipe_whiteboard --rounds 3
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
from dataclasses import replace

import torch

import contactmimic.runs.train as train_module
from contactmimic.bench.train import time_iterations
from contactmimic.registry import get_task, make_env_cfg


def time_training(task: str, every: bool, *, num_envs: int, iterations: int) -> dict:
    def env_cfg(*args, **kwargs):
        cfg = make_env_cfg(*args, **kwargs)
        return replace(cfg, sim=replace(cfg.sim, sensors_every_substep=every))

    train_module.make_env_cfg = env_cfg  # the one route the runner's env is built by
    try:
        cfg = replace(get_task(task).recipe(), init_std=0.3)
        with contextlib.redirect_stdout(io.StringIO()):
            env, runner = train_module.build(task, cfg, num_envs=num_envs, num_threads=1)
    finally:
        train_module.make_env_cfg = make_env_cfg
    timing = time_iterations(runner, iterations)
    env.close()
    steps = num_envs * cfg.num_steps_per_env
    return timing | {"env_steps_per_s": steps / timing["iteration_s"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="motion-wipe_whiteboard")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {"every_substep": [], "last_substep": []}
    for _ in range(args.rounds):
        for every, key in ((True, "every_substep"), (False, "last_substep")):
            rows[key].append(time_training(args.task, every, num_envs=args.num_envs, iterations=args.iterations))
    med = {k: {m: statistics.median(r[m] for r in v) for m in v[0]} for k, v in rows.items()}
    print(json.dumps({"task": args.task, "num_envs": args.num_envs, "rounds": args.rounds, "medians": med,
                      "speedup_env_steps_per_s": med["last_substep"]["env_steps_per_s"]
                      / med["every_substep"]["env_steps_per_s"],
                      "collection_ratio": med["last_substep"]["collection_s"] / med["every_substep"]["collection_s"],
                      "rounds_detail": rows}))


if __name__ == "__main__":
    main()
