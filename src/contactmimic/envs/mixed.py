"""One ``VecEnv`` over several scenes: worlds split across env configs that share observation and
action shapes (e.g. one task on seven different objects).

A MuJoCo batch holds worlds of one compiled model, and objects differ in bodies and meshes, so a
task that "samples over objects" cannot re-draw the object per episode inside one batch. Instead
the worlds are split into fixed, near-equal groups, one ContactEnv per object, stepped in turn
and concatenated: every rollout sees every object in equal share. ``object_index`` says which
world holds which.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from contactmimic.envs.config import EnvCfg
from contactmimic.envs.env import ContactEnv
from contactmimic.errors import ConfigError, check, unknown_name


@dataclass(frozen=True)
class MixedEnvCfg:
    """Named env configs; their ``sim.num_envs`` are the group sizes."""

    parts: tuple[tuple[str, EnvCfg], ...]

    def __post_init__(self) -> None:
        check(len(self.parts) >= 1, "MixedEnvCfg needs at least one part.")
        names = [n for n, _ in self.parts]
        check(len(set(names)) == len(names), f"MixedEnvCfg part names must be unique, got {names}.")

    @property
    def num_envs(self) -> int:
        return sum(cfg.sim.num_envs for _, cfg in self.parts)


def split_worlds(num_envs: int, parts: int) -> list[int]:
    """Near-equal group sizes summing to ``num_envs``, the first groups one larger."""
    if num_envs < parts:
        raise ConfigError(f"num_envs ({num_envs}) must be at least the number of scenes ({parts}).")
    return [num_envs // parts + (1 if i < num_envs % parts else 0) for i in range(parts)]


class MixedEnv(VecEnv):
    def __init__(self, cfg: MixedEnvCfg) -> None:
        self.cfg = cfg
        self.names = [name for name, _ in cfg.parts]
        self.envs = [ContactEnv(part) for _, part in cfg.parts]
        first = self.envs[0]
        for name, env in zip(self.names, self.envs, strict=True):
            if env.num_actions != first.num_actions or env.max_episode_length != first.max_episode_length:
                raise ConfigError(
                    f"MixedEnv part {name!r} differs in actions or episode length from {self.names[0]!r}."
                )
            for group, value in env.get_observations().items():
                if value.shape[1:] != first.get_observations()[group].shape[1:]:
                    raise ConfigError(
                        f"MixedEnv part {name!r}: observation group {group!r} has shape "
                        f"{tuple(value.shape[1:])}, {self.names[0]!r} has "
                        f"{tuple(first.get_observations()[group].shape[1:])}."
                    )
        self.sizes = [env.num_envs for env in self.envs]
        self.num_envs = sum(self.sizes)
        self.num_actions = first.num_actions
        self.max_episode_length = first.max_episode_length
        self.device = first.device
        self.step_dt = first.step_dt
        self.object_index = torch.repeat_interleave(torch.arange(len(self.envs)), torch.tensor(self.sizes)).to(
            first.device
        )
        """(N,) which part (index into ``names``) each world belongs to."""

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.cat([env.episode_length_buf for env in self.envs])

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        for env, chunk in zip(self.envs, torch.split(value, self.sizes), strict=True):
            env.episode_length_buf = chunk.clone()

    def get_observations(self) -> TensorDict:
        return torch.cat([env.get_observations() for env in self.envs], dim=0)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        if actions.shape != (self.num_envs, self.num_actions):
            raise ConfigError(
                f"step: actions must have shape ({self.num_envs}, {self.num_actions}), got {tuple(actions.shape)}."
            )
        results = [env.step(chunk) for env, chunk in zip(self.envs, torch.split(actions, self.sizes), strict=True)]
        obs = torch.cat([r[0] for r in results], dim=0)
        rewards = torch.cat([r[1] for r in results])
        dones = torch.cat([r[2] for r in results])
        extras = {
            "time_outs": torch.cat([r[3]["time_outs"] for r in results]),
            "log": _merge_logs([r[3]["log"] for r in results], self.sizes),
        }
        return obs, rewards, dones, extras

    def state_dict(self) -> dict:
        """Each part's ``ContactEnv.state_dict``, in the parts' order."""
        return {"parts": [env.state_dict() for env in self.envs]}

    def load_state_dict(self, state: dict) -> None:
        parts = state.get("parts", [])
        if len(parts) != len(self.envs):
            raise ConfigError(f"MixedEnv: the saved state has {len(parts)} parts; this env has {len(self.envs)}.")
        for env, part in zip(self.envs, parts, strict=True):
            env.load_state_dict(part)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _merge_logs(logs: Sequence[dict], sizes: Sequence[int]) -> dict:
    """World-weighted means of the keys every part logged this step; totals are summed."""
    merged = {}
    for key in set().union(*logs):
        present = [(log[key], n) for log, n in zip(logs, sizes, strict=True) if key in log]
        values = [float(v) for v, _ in present]
        if key.endswith("_total") or key == "Sim/diverged_resets":
            merged[key] = sum(values)
        else:
            weight = sum(n for _, n in present)
            merged[key] = sum(v * n for v, (_, n) in zip(values, present, strict=True)) / weight
    return merged


def with_sim(cfg: EnvCfg | MixedEnvCfg, **changes) -> EnvCfg | MixedEnvCfg:
    """``cfg`` with fields of its ``SimCfg`` replaced (every part's, for a mixed config), e.g.
    ``num_envs=64, backend='warp', device='cuda:0'``; an unknown field is a ConfigError naming the
    valid ones. This is the one route by which sim settings reach a task: factories build the task
    with the default ``SimCfg``, and ``registry.make_env_cfg`` (which the runs, the benchmarks and the
    CLI use) applies the caller's settings here. A mixed config's ``num_envs`` is the total, split
    near-evenly among its parts. A setting given as None keeps the config's."""
    from dataclasses import fields, replace

    from contactmimic.sim import SimCfg

    changes = {k: v for k, v in changes.items() if v is not None}  # None keeps the setting
    valid = {f.name for f in fields(SimCfg)}
    for key in changes:
        if key not in valid:
            raise unknown_name("sim setting", key, valid)
    if isinstance(cfg, MixedEnvCfg):
        sizes = (
            split_worlds(changes["num_envs"], len(cfg.parts))
            if "num_envs" in changes
            else [part.sim.num_envs for _, part in cfg.parts]
        )
        return MixedEnvCfg(
            tuple(
                (name, with_sim(part, **(changes | {"num_envs": n})))
                for (name, part), n in zip(cfg.parts, sizes, strict=True)
            )
        )
    return replace(cfg, sim=replace(cfg.sim, **changes))


def make_env(cfg: EnvCfg | MixedEnvCfg) -> ContactEnv | MixedEnv:
    """The env a config describes."""
    return MixedEnv(cfg) if isinstance(cfg, MixedEnvCfg) else ContactEnv(cfg)
