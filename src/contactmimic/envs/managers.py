"""The five term managers of an env: commands, observations, rewards, terminations, events.

Each owns its terms (built once from config), their weights and their per-episode logging; the env
calls them in a fixed order every step. They hold no task knowledge.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict

from contactmimic.envs.config import CommandTermCfg, EventTermCfg, ObsGroupCfg, RewardTermCfg, TerminationTermCfg
from contactmimic.envs.term import build_term
from contactmimic.errors import ConfigError, unknown_name


def _as_column(name: str, value: torch.Tensor, num_envs: int) -> torch.Tensor:
    if value.dim() == 1:
        value = value.unsqueeze(-1)
    if value.dim() != 2 or value.shape[0] != num_envs:
        raise ConfigError(f"Observation term {name!r} must return (num_envs, D), got {tuple(value.shape)}.")
    return value


def _reset_terms(terms, env_ids: torch.Tensor) -> None:
    """Class terms that keep per-world state define ``reset(env_ids)``; call it for ending episodes."""
    for _, term in terms:
        reset = getattr(term, "reset", None)
        if reset is not None:
            reset(env_ids)


class CommandManager:
    """Owns the command terms: resets them for new episodes, steps them after the physics, and
    hands them out by name (``term``) to the terms that read them."""

    def __init__(self, env: Any, terms: dict[str, CommandTermCfg]) -> None:
        self._terms = {name: build_term(env, name, cfg) for name, cfg in terms.items()}

    def term(self, name: str) -> Any:
        if name not in self._terms:
            raise unknown_name("command", name, self._terms)
        return self._terms[name]

    def reset(self, env_ids: torch.Tensor) -> None:
        for term in self._terms.values():
            term.reset(env_ids)

    def state_dict(self) -> dict:
        """Per term with a ``state_dict`` (state that outlives episodes), that state."""
        return {name: term.state_dict() for name, term in self._terms.items() if hasattr(term, "state_dict")}

    def load_state_dict(self, state: dict) -> None:
        for name, term_state in state.items():
            if name in self._terms and hasattr(self._terms[name], "load_state_dict"):
                self._terms[name].load_state_dict(term_state)

    def step(self, dt: float) -> None:
        for term in self._terms.values():
            term.step(dt)


class ObservationManager:
    """Computes every observation group; groups with history keep a (N, K, D) ring of frames.

    A term config shared by several groups (the same ``ObsTermCfg`` object) is computed once per
    step and reused, so a critic group that extends the actor group costs only its extra terms.
    """

    def __init__(self, env: Any, groups: dict[str, ObsGroupCfg]) -> None:
        self._env = env
        built: dict[int, Any] = {}
        self._groups = {}
        for group, cfg in groups.items():
            self._groups[group] = []
            for name, term_cfg in cfg.terms.items():
                if id(term_cfg) not in built:
                    built[id(term_cfg)] = build_term(env, name, term_cfg)
                self._groups[group].append((name, built[id(term_cfg)], term_cfg))
        self._history_length = {g: cfg.history_length for g, cfg in groups.items()}
        self._noise = {g: dict(cfg.noise) for g, cfg in groups.items()}
        self._noise_columns: dict[str, torch.Tensor] = {}
        self._history: dict[str, torch.Tensor] = {}
        self._layout: dict[str, list[tuple[str, int]]] = {}

    @property
    def layout(self) -> dict[str, list[tuple[str, int]]]:
        """Per group, its terms' names and widths in concatenation order (from the last compute)."""
        return {g: list(v) for g, v in self._layout.items()}

    def _frame(self, group: str, cache: dict[int, torch.Tensor]) -> torch.Tensor:
        parts = []
        for name, term, cfg in self._groups[group]:
            value = cache.get(id(cfg))
            if value is None:
                value = _as_column(name, term(self._env), self._env.num_envs)
                if cfg.scale != 1.0:
                    value = value * cfg.scale
                if cfg.clip is not None:
                    value = value.clamp(-cfg.clip, cfg.clip)
                cache[id(cfg)] = value
            parts.append(value)
        self._layout[group] = [
            (name, int(p.shape[-1])) for (name, _, _), p in zip(self._groups[group], parts, strict=True)
        ]
        frame = torch.cat(parts, dim=-1) if len(parts) > 1 else parts[0]  # (N, D)
        frame = frame if frame.dtype == torch.float32 else frame.float()
        widths = self._noise_widths(group, frame)
        if widths is not None:  # one draw for the group: a draw per term cost ~10 us each
            noise = torch.rand(frame.shape, generator=self._env.generator, device=frame.device) * 2 - 1
            frame = frame + widths * noise
        return frame

    def _noise_widths(self, group: str, frame: torch.Tensor) -> torch.Tensor | None:
        """(D,) each column's noise half-width in ``group`` (0 where a term has none), or None
        when the group has no noise; built once from the group's layout."""
        if not self._noise[group]:
            return None
        widths = self._noise_columns.get(group)
        if widths is None:
            widths = torch.cat(
                [torch.full((width,), float(self._noise[group].get(name, 0.0))) for name, width in self._layout[group]]
            ).to(frame.device)
            self._noise_columns[group] = widths
        return widths

    def reset(self, env_ids: torch.Tensor) -> None:
        """Tell stateful terms (those with ``reset(env_ids)``) that these worlds start new episodes."""
        seen = set()
        for terms in self._groups.values():
            for name, term, cfg in terms:
                if id(cfg) not in seen:
                    seen.add(id(cfg))
                    _reset_terms([(name, term)], env_ids)

    def compute(self, reset_ids: torch.Tensor | None = None) -> TensorDict:
        """All groups now. Worlds in ``reset_ids`` start their history afresh from this frame."""
        out = {}
        cache: dict[int, torch.Tensor] = {}
        for group, length in self._history_length.items():
            frame = self._frame(group, cache)
            if length == 0:
                out[group] = frame
                continue
            history = self._history.get(group)
            if history is None:
                history = frame.unsqueeze(1).repeat(1, length, 1)  # (N, K, D)
            else:
                history = torch.cat([history[:, 1:], frame.unsqueeze(1)], dim=1)
                if reset_ids is not None and reset_ids.numel():
                    history[reset_ids] = frame[reset_ids].unsqueeze(1).expand(-1, length, -1)
            self._history[group] = history
            out[group] = history
        return TensorDict(out, batch_size=[self._env.num_envs], device=self._env.device)


def ramp_scale(step: int, ramp: tuple[int, int]) -> float:
    """The share of its weight a ramped term has at ``step``: 0 before ``start``, 1 from ``end``,
    linear between."""
    start, end = ramp
    if step >= end:
        return 1.0
    if step < start:
        return 0.0
    return (step - start) / (end - start)


class RewardManager:
    """Sum of weighted terms times the control period; per-term episode sums logged at reset."""

    def __init__(self, env: Any, terms: dict[str, RewardTermCfg]) -> None:
        self._env = env
        self._terms = [(n, build_term(env, n, t)) for n, t in terms.items() if t.weight != 0.0]
        self._weights = torch.tensor([t.weight for t in terms.values() if t.weight != 0.0], device=env.device)
        self._ramps = [t.ramp for t in terms.values() if t.weight != 0.0]
        self._episode_sums = torch.zeros(len(self._terms), env.num_envs, device=env.device)  # (T, N)

    def weights(self) -> torch.Tensor:
        """(T,) the terms' weights at the env's current control step (``RewardTermCfg.ramp``)."""
        if not any(self._ramps):
            return self._weights
        step = self._env.common_step_counter
        scale = [1.0 if r is None else ramp_scale(step, r) for r in self._ramps]
        return self._weights * torch.tensor(scale, dtype=self._weights.dtype, device=self._weights.device)

    def compute(self, dt: float) -> torch.Tensor:
        """(N,) this step's reward."""
        n = self._env.num_envs
        if not self._terms:
            return torch.zeros(n, device=self._env.device)
        values = []
        for name, term in self._terms:
            value = term(self._env)
            if value.shape != (n,):
                raise ConfigError(f"Reward term {name!r} must return (num_envs,), got {tuple(value.shape)}.")
            values.append(value)
        weighted = torch.stack(values).float() * (self.weights() * dt).unsqueeze(1)  # (T, N)
        self._episode_sums += weighted
        return weighted.sum(dim=0)

    def reset(self, env_ids: torch.Tensor, episode_length_s: float) -> dict[str, float]:
        """Mean per-second episode sums of the worlds ending now, then zeroed (floats: one
        conversion for all terms rather than a tensor per term, on a path that runs every step)."""
        means = (self._episode_sums[:, env_ids].mean(dim=1) / episode_length_s).tolist()
        self._episode_sums[:, env_ids] = 0.0
        _reset_terms(self._terms, env_ids)
        return {f"Episode_Reward/{name}": means[i] for i, (name, _) in enumerate(self._terms)}


class TerminationManager:
    """OR of termination terms; time-out terms are reported separately as truncations."""

    def __init__(self, env: Any, terms: dict[str, TerminationTermCfg]) -> None:
        self._env = env
        self._terms = [(n, build_term(env, n, t), t.time_out) for n, t in terms.items()]
        self._counts = {n: torch.zeros(env.num_envs, dtype=torch.bool, device=env.device) for n, _, _ in self._terms}
        self.terminated = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
        """(N,) bool: the last compute's terminations (time-outs excluded); all False before the first step."""

    def compute(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(terminated, time_outs), each (N,) bool."""
        n = self._env.num_envs
        terminated = torch.zeros(n, dtype=torch.bool, device=self._env.device)
        time_outs = torch.zeros_like(terminated)
        for name, term, is_time_out in self._terms:
            value = term(self._env).bool()
            if value.shape != terminated.shape:
                raise ConfigError(f"Termination term {name!r} must return (num_envs,), got {tuple(value.shape)}.")
            self._counts[name] = value
            if is_time_out:
                time_outs |= value
            else:
                terminated |= value
        self.terminated = terminated
        return terminated, time_outs

    @property
    def names(self) -> list[str]:
        """The termination terms' names, in config order."""
        return [name for name, _, _ in self._terms]

    def value(self, name: str) -> torch.Tensor:
        """(N,) bool: what termination term ``name`` returned this step."""
        if name not in self._counts:
            raise ConfigError(f"No termination term {name!r}; terms: {sorted(self._counts)}.")
        return self._counts[name]

    def reset(self, env_ids: torch.Tensor) -> dict[str, float]:
        """The fraction of the worlds ending now that each term ended (floats, as the rewards')."""
        fractions = torch.stack(list(self._counts.values()), dim=1)[env_ids].float().mean(dim=0).tolist()
        out = {f"Episode_Termination/{n}": f for n, f in zip(self._counts, fractions, strict=True)}
        _reset_terms([(n, t) for n, t, _ in self._terms], env_ids)
        return out


class EventManager:
    """Runs event terms ``f(env, env_ids)`` at startup, at reset, or on an interval per world."""

    def __init__(self, env: Any, terms: dict[str, EventTermCfg]) -> None:
        self._env = env
        self._by_mode: dict[str, list] = {"startup": [], "reset": [], "interval": []}
        for name, cfg in terms.items():
            self._by_mode[cfg.mode].append((name, build_term(env, name, cfg), cfg))
        self._intervals = {name: cfg.interval_s for name, _, cfg in self._by_mode["interval"]}
        self._time_left = {name: self._draw(name, env.num_envs) for name in self._intervals}

    def _draw(self, name: str, count: int) -> torch.Tensor:
        """(count,) seconds to each world's next run of interval event ``name``."""
        interval = self._intervals[name]
        if isinstance(interval, tuple):
            low, high = interval
            return low + (high - low) * torch.rand(count, generator=self._env.generator, device=self._env.device)
        return torch.full((count,), float(interval), device=self._env.device)

    def apply(self, mode: str, env_ids: torch.Tensor) -> None:
        for _, term, _ in self._by_mode[mode]:
            term(self._env, env_ids)

    def step(self, dt: float) -> None:
        for name, term, _ in self._by_mode["interval"]:
            left = self._time_left[name]
            left -= dt
            due = torch.nonzero(left <= 0).flatten()
            if due.numel():
                left[due] = self._draw(name, due.numel())
                term(self._env, due)
