"""Simulator benchmark: env steps/s of a task against raw MuJoCo stepping of the same model.

Two raw baselines, both in the same process, same world count, thread count and substeps:

- ``raw_steps_per_s`` (the ratio's denominator): the time the env's own run spent inside
  ``mujoco.batch.Batch.step``, i.e. raw MuJoCo stepping of exactly the states the env visited.
  Everything else the env does (actions, PD targets, sensor copies, divergence checks, contact
  decoding, rewards, terminations, resets, observations) is the overhead the ratio measures.
- ``raw_replay_steps_per_s``: a separate batch replaying the PD targets the env applied, with no
  resets. It is the cheapest loop MuJoCo offers, but its worlds drift to other states (a hand
  that is never reset flies off the handle and stops touching it), so on contact-rich tasks it
  simulates a lighter workload; it is reported, with ``ratio_replay``, for comparison.

The env steps under ``torch.inference_mode()``, as rsl_rl's rollout steps it in training (autograd's
bookkeeping skipped on each of the env's ~360 small operations a step: ratio +0.01-0.02 on
``sit-chair``, docs/benchmarks.md). Rounds are interleaved (the machines are shared and noisy);
figures are medians over rounds. The stepping mechanisms the backend could be built on are measured
too (``mechanisms``), in control steps x worlds per second.

With ``backend='warp'`` the env runs on the Warp backend and the replay baseline is raw
``mujoco_warp.step`` of the same model, same world count and buffer sizes (its substeps captured as
one CUDA graph on a GPU, as the backend does); ``raw_steps_per_s`` is again the time the env's run
spent in MuJoCo Warp's substeps (synchronized).
"""

from __future__ import annotations

import datetime
import os
import platform
import statistics
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import mujoco
import numpy as np
import torch
from mujoco import batch as mj_batch
from mujoco import rollout as mj_rollout

from contactmimic.envs.config import EnvCfg
from contactmimic.envs.env import ContactEnv
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg


def _rate(fn, steps: int, num_envs: int) -> float:
    start = time.perf_counter()
    fn(steps)
    return steps * num_envs / (time.perf_counter() - start)


def _env_runner(env: ContactEnv, seed: int, physics_rates: list[float] | None = None):
    gen = torch.Generator().manual_seed(seed)
    actions = torch.rand((64, env.num_envs, env.num_actions), generator=gen) * 2 - 1

    def run(steps: int) -> None:
        physics_before = env.sim.physics_seconds
        with torch.inference_mode():  # as rsl_rl's OnPolicyRunner collects its rollouts
            for i in range(steps):
                env.step(actions[i % 64])
        if physics_rates is not None:
            physics_rates.append(steps * env.num_envs / (env.sim.physics_seconds - physics_before))

    return run


def _env_controls(env: ContactEnv, seed: int) -> np.ndarray:
    """(64, num_envs, nu) the controls the env itself applies under random actions, so that the raw
    baseline simulates the same kind of motion (same targets, same contacts) as the env."""
    run, ctrl = _env_runner(env, seed), []
    for _ in range(64):
        run(1)
        ctrl.append(env.sim.ctrl.detach().cpu().double().numpy().copy())
    return np.stack(ctrl)


def _batch_runner(model: mujoco.MjModel, num_envs: int, num_threads: int, decimation: int, controls: np.ndarray):
    batch = mj_batch.Batch(model, num_envs, num_threads)
    batch.reset(keyframe=0 if model.nkey else -1)
    ctrl = batch.bind("ctrl")

    def run(steps: int) -> None:
        for i in range(steps):
            ctrl[:] = controls[i % 64]
            batch.step(nstep=decimation)

    return run


def _warp_runner(env: ContactEnv, controls: np.ndarray):
    """Raw MuJoCo Warp stepping of the env's model with the env's controls (no resets, no env work)."""
    from contactmimic.sim.warp import import_warp, put_model

    wp, mjw = import_warp()
    sim = env.sim
    device = sim.wp_device
    with wp.ScopedDevice(device):
        model = put_model(sim.model)
        data = mjw.make_data(sim.model, nworld=sim.num_envs, nconmax=sim.nconmax, njmax=sim.njmax)
        if sim.model.nkey:
            mjw.reset_data_keyframe(model, data, 0)
    ctrl = wp.to_torch(data.ctrl)
    controls_t = torch.as_tensor(controls, dtype=torch.float32, device=ctrl.device)
    graph = None

    def substeps() -> None:
        for _ in range(sim.decimation):
            mjw.step(model, data)

    def run(steps: int) -> None:
        nonlocal graph
        with wp.ScopedDevice(device):
            for i in range(steps):
                ctrl.copy_(controls_t[i % 64])
                if device.startswith("cuda") and sim.cfg.cuda_graph:
                    if graph is None:
                        with wp.ScopedCapture() as capture:
                            substeps()
                        graph = capture.graph
                    wp.capture_launch(graph)
                else:
                    substeps()
            wp.synchronize_device(device)

    return run


def _rollout_runner(model: mujoco.MjModel, num_envs: int, num_threads: int, decimation: int, controls: np.ndarray):
    pool = mj_rollout.Rollout(nthread=num_threads)
    datas = [mujoco.MjData(model) for _ in range(max(num_threads, 1))]
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    state0 = np.empty(mujoco.mj_stateSize(model, full))
    mujoco.mj_getState(model, data, state0, full)
    state = np.tile(state0, (num_envs, 1))
    out_state = np.empty((num_envs, decimation, state.shape[1]))
    out_sensor = np.empty((num_envs, decimation, model.nsensordata))

    def run(steps: int) -> None:
        nonlocal state
        for i in range(steps):
            ctrl = np.repeat(controls[i % 64][:, None, :], decimation, axis=1)
            pool.rollout(model, datas, state, ctrl, nstep=decimation, state=out_state, sensordata=out_sensor)
            state = out_state[:, -1].copy()

    return run


def _threads_runner(model: mujoco.MjModel, num_envs: int, num_threads: int, decimation: int, controls: np.ndarray):
    datas = [mujoco.MjData(model) for _ in range(num_envs)]
    for d in datas:
        if model.nkey:
            mujoco.mj_resetDataKeyframe(model, d, 0)
    chunks = [datas[k::num_threads] for k in range(num_threads)]
    pool = ThreadPoolExecutor(max_workers=num_threads)

    def work(chunk, ctrl_rows):
        for d, u in zip(chunk, ctrl_rows, strict=True):
            d.ctrl[:] = u
            for _ in range(decimation):
                mujoco.mj_step(model, d)

    def run(steps: int) -> None:
        for i in range(steps):
            ctrl = controls[i % 64]
            futures = [pool.submit(work, c, ctrl[k::num_threads]) for k, c in enumerate(chunks)]
            for f in futures:
                f.result()

    return run


def bench_sim(
    *,
    task: str,
    num_envs: int = 64,
    num_threads: int = 2,
    steps: int = 300,
    rounds: int = 5,
    mechanisms: bool = True,
    seed: int = 0,
    backend: str = "cpu",
    device: str = "cpu",
) -> dict:
    """Run the benchmark and return its JSON-ready result."""
    cfg = make_env_cfg(task, num_envs=num_envs, num_threads=num_threads, seed=seed)
    if not isinstance(cfg, EnvCfg):
        raise ConfigError(
            f"bench sim measures one scene against raw MuJoCo; {task!r} mixes several. "
            "Benchmark one of its single-object tasks instead."
        )
    cfg = replace(cfg, sim=replace(cfg.sim, backend=backend, device=device))
    env = ContactEnv(cfg)
    model, decimation = env.model, env.sim.decimation
    controls = _env_controls(env, seed + 1)
    in_run: list[float] = []
    warp = backend == "warp"
    runners = {
        "env": _env_runner(env, seed, in_run),
        "replay": _warp_runner(env, controls)
        if warp
        else _batch_runner(model, num_envs, num_threads, decimation, controls),
    }
    mechanisms = mechanisms and not warp  # the C engine's stepping mechanisms
    if mechanisms:
        runners["rollout"] = _rollout_runner(model, num_envs, num_threads, decimation, controls)
        runners["threads"] = _threads_runner(model, num_envs, num_threads, decimation, controls)
    for run in runners.values():  # warm-up: caches, thread pools, first-call allocations
        run(max(steps // 10, 5))
    in_run.clear()
    rates: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(rounds):
        for name, run in runners.items():
            rates[name].append(_rate(run, steps, num_envs))
    rates["raw"] = in_run
    med = {name: statistics.median(r) for name, r in rates.items()}
    ratios = [e / r for e, r in zip(rates["env"], rates["raw"], strict=True)]
    ratios_replay = [e / r for e, r in zip(rates["env"], rates["replay"], strict=True)]
    result = {
        "benchmark": "sim",
        "task": task,
        "num_envs": num_envs,
        "num_threads": num_threads,
        "decimation": decimation,
        "physics_dt": env.sim.physics_dt,
        "steps_per_round": steps,
        "rounds": rounds,
        "env_in_inference_mode": True,
        "env_steps_per_s": med["env"],
        "raw_steps_per_s": med["raw"],
        "ratio": statistics.median(ratios),
        "ratio_per_round": ratios,
        "raw_replay_steps_per_s": med["replay"],
        "ratio_replay": statistics.median(ratios_replay),
        "physics_steps_per_s": med["raw"] * decimation,
        "diverged_resets": env.sim.num_diverged,
        "mujoco_version": mujoco.__version__,
        "torch_version": torch.__version__,
        "backend": cfg.sim.backend,
        "device": str(env.device),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "processor": platform.machine()},
        "date": datetime.date.today().isoformat(),
    }
    if mechanisms:
        result["mechanisms"] = {"batch": med["replay"], "rollout": med["rollout"], "threads": med["threads"]}
    env.close()
    return result
