"""What an off-policy learner's updates would cost here, against PPO's, on one CPU thread.

The issue on tracking quality names FastSAC (holosoma) and FastTD3 as the sample-efficient
alternative to PPO. Before writing one, this times the update each would run per env step on this
machine, in one process so both see the same load:

- **PPO** (the tracking recipe): 5 epochs x 4 minibatches over 64 worlds x 24 steps, actor
  obs -> 512 -> 256 -> 128 -> 29 and critic the same to 1, ELU, Adam;
- **FastSAC** (holosoma's G1 settings): batch 8192, 8 critic updates per env step (the actor every
  4th), two C51 critics 768 -> 384 -> 192 -> 101 atoms with layer norm, actor 512 -> 256 -> 128,
  SiLU, AdamW, a target critic pass and an actor pass per critic update.

Only the network arithmetic is timed (no replay sampling, no env): a lower bound on the learner's
cost. Prints JSON: seconds per update and the env steps per second the update alone would allow at
64 worlds; PPO's update also under bfloat16 autocast, beside its float32 one. ``--updates-per-step``
scales FastSAC's updates per env step (holosoma runs 4096 worlds; fewer updates per step trade sample
efficiency for time).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/offpolicy_cost.py --repeats 3
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import torch
from torch import nn

ACTOR_OBS, CRITIC_OBS, ACTIONS = 160, 290, 29
"""The wipe task's actor and critic observation sizes (rounded) and the G1's 29 actions."""


def mlp(sizes, act, norm=False) -> nn.Sequential:
    layers = []
    for a, b in itertools.pairwise(sizes[:-1]):
        layers += [nn.Linear(a, b)] + ([nn.LayerNorm(b)] if norm else []) + [act()]
    return nn.Sequential(*layers, nn.Linear(sizes[-2], sizes[-1]))


def ppo_update_seconds(repeats: int, bf16: bool = False) -> float:
    """One PPO update of the recipe's shape: 20 minibatches of 384 samples, actor and critic; ``bf16``:
    the forward passes under CPU autocast to bfloat16 (this machine's AVX-512 BF16), weights and the
    optimizer in float32."""
    actor = mlp((ACTOR_OBS, 512, 256, 128, ACTIONS), nn.ELU)
    critic = mlp((CRITIC_OBS, 512, 256, 128, 1), nn.ELU)
    opt = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=3e-4)
    batch = 64 * 24 // 4
    obs, cobs, act = torch.randn(batch, ACTOR_OBS), torch.randn(batch, CRITIC_OBS), torch.randn(batch, ACTIONS)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(5 * 4):
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                mean = actor(obs)
                loss = (mean.float() - act).square().mean() + critic(cobs).float().square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        best = min(best, time.perf_counter() - start)
    return best


def fastsac_update_seconds(repeats: int, batch: int) -> float:
    """One FastSAC critic update (target pass, two C51 critics, AdamW) plus a quarter of an actor update."""
    critics = nn.ModuleList(mlp((CRITIC_OBS + ACTIONS, 768, 384, 192, 101), nn.SiLU, norm=True) for _ in range(2))
    target = nn.ModuleList(mlp((CRITIC_OBS + ACTIONS, 768, 384, 192, 101), nn.SiLU, norm=True) for _ in range(2))
    actor = mlp((ACTOR_OBS, 512, 256, 128, 2 * ACTIONS), nn.SiLU, norm=True)
    opt_c = torch.optim.AdamW(critics.parameters(), lr=3e-4, weight_decay=1e-3)
    opt_a = torch.optim.AdamW(actor.parameters(), lr=3e-4, weight_decay=1e-3)
    obs, cobs = torch.randn(batch, ACTOR_OBS), torch.randn(batch, CRITIC_OBS)
    act = torch.randn(batch, ACTIONS)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(4):  # four critic updates, one actor update
            with torch.no_grad():
                next_act = torch.tanh(actor(obs)[:, :ACTIONS])
                target_logits = torch.stack([q(torch.cat([cobs, next_act], 1)) for q in target])
                target_probs = target_logits.softmax(-1)
            logits = torch.stack([q(torch.cat([cobs, act], 1)) for q in critics])
            loss = -(target_probs * logits.log_softmax(-1)).sum(-1).mean()
            opt_c.zero_grad()
            loss.backward()
            opt_c.step()
            if k == 3:
                a = torch.tanh(actor(obs)[:, :ACTIONS])
                q = torch.stack([c(torch.cat([cobs, a], 1)) for c in critics]).softmax(-1).mean()
                opt_a.zero_grad()
                (-q).backward()
                opt_a.step()
        best = min(best, (time.perf_counter() - start) / 4)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batch", type=int, default=8192)
    parser.add_argument("--updates-per-step", type=float, default=8.0)
    parser.add_argument("--worlds", type=int, default=64)
    args = parser.parse_args()
    torch.manual_seed(0)
    ppo = ppo_update_seconds(args.repeats)
    ppo_bf16 = ppo_update_seconds(args.repeats, bf16=True)
    sac = fastsac_update_seconds(args.repeats, args.batch)
    ppo_steps = 64 * 24  # env steps one PPO update serves
    sac_per_step = sac * args.updates_per_step  # seconds of updates per env step of all worlds
    print(json.dumps({
        "threads": torch.get_num_threads(),
        "ppo_update_s": round(ppo, 4), "ppo_env_steps_per_update_s": round(ppo_steps / ppo, 1),
        "ppo_update_bf16_s": round(ppo_bf16, 4), "ppo_fp32_over_bf16": round(ppo / ppo_bf16, 2),
        "fastsac_update_s": round(sac, 4), "fastsac_batch": args.batch,
        "fastsac_updates_per_env_step": args.updates_per_step, "worlds": args.worlds,
        "fastsac_env_steps_per_update_s": round(args.worlds / sac_per_step, 1),
        "ratio_ppo_over_fastsac": round((ppo_steps / ppo) / (args.worlds / sac_per_step), 1)}))


if __name__ == "__main__":
    main()
