"""How much of the leg joints' torque a G1 policy uses after the start, falls against survivors: per joint
group, the mean over episodes of the peak and of the mean |actuator force| / force limit over the first
``--window-s`` seconds, and the share of those steps at the limit. A policy that falls while its joints sit
far below their limits is not short of torque; one pinned at the limits is. ``--servos`` replaces the policy
by the action whose PD targets are the reference's joints at the clock (the servos replaying the clip, no
feedback from the policy): the baseline of what the servos alone do from the same starts. Prints one JSON
object.

    .venv/bin/python scripts/torque_use.py src/contactmimic/policies/lean_on_backrest_1.onnx --episodes 64
    .venv/bin/python scripts/torque_use.py src/contactmimic/policies/lean_on_backrest_1.onnx --servos
"""

from __future__ import annotations

import argparse
import json
import sys

import mujoco
import numpy as np
import torch

from contactmimic.errors import ConfigError
from contactmimic.eval.contact_eval import condition_env, record_episodes

GROUPS = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--start", default="kicked", choices=("still", "kicked"))
    parser.add_argument("--window-s", type=float, default=1.2)
    parser.add_argument("--servos", action="store_true", help="the servos alone, replaying the reference's joints")
    args = parser.parse_args()
    try:
        _, env, actor = condition_env(
            args.policy, "original-on", episodes=args.episodes, num_threads=1, start=args.start
        )
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    model = env.sim.model
    force = env.sim._batch.bind("actuator_force")  # (N, nu), live
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    limit = np.abs(model.actuator_forcerange[:, 1]).copy()
    limit[limit == 0] = np.inf
    used = []
    step = env.step

    def step_and_read(action):
        out = step(action)
        used.append(np.abs(force) / limit)
        return out

    env.step = step_and_read
    policy = _servos(env) if args.servos else actor
    logs = record_episodes(env, lambda obs: policy(obs), seed=1000)
    use = np.stack(used)  # (T, N, nu)
    window = round(args.window_s / env.step_dt)
    fell = np.array([log.terminated for log in logs])
    length = np.array([len(log.body_pos) for log in logs])
    out = {
        "policy": args.policy,
        "start": args.start,
        "servos": args.servos,
        "fell": int(fell.sum()),
        "episodes": len(logs),
        "window_s": args.window_s,
        "groups": {},
    }
    for group in GROUPS:
        cols = [i for i, n in enumerate(names) if f"_{group}" in n]
        out["groups"][group] = {"limit_nm": float(limit[cols[0]])}
        for label, chosen in (("fell", fell), ("survived", ~fell)):
            rows = [use[: min(window, length[e]), e][:, cols] for e in np.flatnonzero(chosen)]
            if not rows:
                continue
            out["groups"][group][label] = {
                "peak": round(float(np.mean([r.max() for r in rows])), 3),
                "mean": round(float(np.mean([r.mean() for r in rows])), 3),
                "at_limit": round(float(np.mean([(r > 0.98).mean() for r in rows])), 4),
            }
    print(json.dumps(out))
    env.close()
    return 0


def _servos(env):
    """The action whose PD targets are the reference's joint positions now: zero in the ``reference``
    action mode, (reference - knees-bent default) / scale in the ``offset`` mode."""
    from contactmimic.assets.g1.robot import action_scale, joint_order, knees_bent_ctrl
    from contactmimic.tasks.humanoid.commands import motion_command

    scale = torch.tensor(action_scale(joint_order()))
    default = torch.as_tensor(knees_bent_ctrl())

    def act(obs):
        if env.cfg.actions.mode == "reference":
            return torch.zeros(env.num_envs, env.num_actions)
        m = motion_command(env).state
        return ((m.joint_pos[m.time].double() - default) / scale).float()

    return act


if __name__ == "__main__":
    sys.exit(main())
