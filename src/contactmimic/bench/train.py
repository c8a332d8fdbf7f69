"""Training benchmark: wall time per PPO iteration of each method, split into rollout collection
and policy update, all methods on the same task, worlds and budget in one process.

The update time is measured around rsl_rl's ``alg.update()``; collection is the rest of the
iteration (env steps, action sampling, storage, returns). The first iteration of each method is a
warm-up and is not counted.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import os
import platform
import statistics
import time

import torch

from contactmimic.rl.configs import TrainCfg
from contactmimic.runs.train import build


def _time_method(
    task: str, method: str, *, num_envs: int, iterations: int, num_steps_per_env: int, num_threads: int | None
) -> dict:
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints models and iteration summaries
        env, runner = build(
            task,
            TrainCfg(method=method, num_steps_per_env=num_steps_per_env),
            num_envs=num_envs,
            num_threads=num_threads,
        )
    timing = time_iterations(runner, iterations)
    env.close()
    params = sum(p.numel() for model in (runner.alg.actor, runner.alg.critic) for p in model.parameters())
    return timing | {"parameters": params}


def time_iterations(runner, iterations: int) -> dict:
    """Median wall seconds of ``iterations`` PPO iterations of ``runner`` after one warm-up, split
    into the update (rsl_rl's ``alg.update()``) and collection (the rest)."""
    update_times: list[float] = []
    update = runner.alg.update

    def timed_update():
        start = time.perf_counter()
        out = update()
        update_times.append(time.perf_counter() - start)
        return out

    runner.alg.update = timed_update
    totals = []
    with contextlib.redirect_stdout(io.StringIO()):
        runner.learn(1)  # warm-up
        update_times.clear()
        for _ in range(iterations):
            start = time.perf_counter()
            runner.learn(1)
            totals.append(time.perf_counter() - start)
    runner.alg.update = update
    iteration_s, update_s = statistics.median(totals), statistics.median(update_times)
    return {"iteration_s": iteration_s, "update_s": update_s, "collection_s": iteration_s - update_s}


def bench_train(
    *,
    task: str,
    num_envs: int = 64,
    iterations: int = 2,
    num_steps_per_env: int = 32,
    methods: tuple[str, ...] = ("state_only", "pica"),
    num_threads: int | None = None,
) -> dict:
    results = {
        m: _time_method(
            task,
            m,
            num_envs=num_envs,
            iterations=iterations,
            num_steps_per_env=num_steps_per_env,
            num_threads=num_threads,
        )
        for m in methods
    }
    base = results.get("state_only")
    if base is not None:
        for r in results.values():
            r["ratio_to_state_only"] = r["iteration_s"] / base["iteration_s"]
    return {
        "benchmark": "train",
        "task": task,
        "num_envs": num_envs,
        "num_steps_per_env": num_steps_per_env,
        "iterations": iterations,
        "methods": results,
        "torch_version": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "date": datetime.date.today().isoformat(),
    }
