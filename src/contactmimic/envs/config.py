"""Typed, frozen configs of an env: its scene, simulation, action, and the four kinds of MDP term.

A term is a plain function ``f(env, **params) -> Tensor`` or, where it needs setup (resolving names
to ids, buffers), a class constructed once as ``cls(env, **params)`` and then called as
``term(env)``. Variants of a task are built by factory functions that return fresh configs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import mujoco

from contactmimic.contact.spec import ContactSpec
from contactmimic.envs.symmetry import MirrorCfg
from contactmimic.errors import check, unknown_name
from contactmimic.sim.backend import SimCfg


@dataclass(frozen=True)
class Scene:
    """A compiled scene and what the env needs to know about it."""

    model: mujoco.MjModel
    """The compiled model; the backend copies it."""
    contact: ContactSpec | None = None
    """Logical contact bodies and object parts, whose sensors the scene builder added."""
    actuators: tuple[str, ...] = ()
    """Actuators the policy drives, in action order (empty: all, in model order)."""


@dataclass(frozen=True)
class TermCfg:
    func: Callable[..., Any]
    """A function ``f(env, **params)``, or a class built as ``cls(env, **params)`` and called ``term(env)``."""
    params: Mapping[str, Any] = field(default_factory=dict)
    """Keyword arguments of the term."""

    def __post_init__(self) -> None:
        check(callable(self.func), f"A term's func must be callable, got {self.func!r}.")


@dataclass(frozen=True)
class ObsTermCfg(TermCfg):
    scale: float = 1.0
    """Multiplies the term's output."""
    clip: float | None = None
    """Clips the scaled output to [-clip, clip] when set."""


@dataclass(frozen=True)
class ObsGroupCfg:
    terms: Mapping[str, ObsTermCfg]
    """Terms concatenated, in order, along the last axis."""
    history_length: int = 0
    """0: the group is (N, D). K > 0: the last K frames, oldest first, (N, K, D)."""
    noise: Mapping[str, float] = field(default_factory=dict)
    """Term name -> half-width of uniform noise added to that term in this group only (after scale
    and clip), e.g. the actor's corrupted joint velocities while the critic reads them clean."""

    def __post_init__(self) -> None:
        check(len(self.terms) > 0, "An observation group needs at least one term.")
        check(self.history_length >= 0, f"history_length must be >= 0, got {self.history_length}.")
        for name, width in self.noise.items():
            if name not in self.terms:
                raise unknown_name("observation term to add noise to", name, self.terms)
            check(width >= 0, f"observation noise of {name!r} must be >= 0, got {width}.")


@dataclass(frozen=True)
class RewardTermCfg(TermCfg):
    weight: float = 1.0
    """The term's output times weight times the control period is added to the step reward."""
    ramp: tuple[int, int] | None = None
    """A curriculum on the weight, ``(start, end)`` in the env's control steps (every world steps once
    per control step; a PPO iteration is ``num_steps_per_env`` of them): no weight before ``start``,
    growing linearly to ``weight`` at ``end`` (``start == end``: switched on there). The count lives in
    the env's ``state_dict``, so a resumed training continues the ramp. mjlab's reward curricula
    change a weight by the same step count."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ramp is not None:
            check(
                len(self.ramp) == 2 and 0 <= self.ramp[0] <= self.ramp[1],
                f"ramp must be (start, end) control steps with 0 <= start <= end, got {self.ramp}.",
            )


@dataclass(frozen=True)
class TerminationTermCfg(TermCfg):
    time_out: bool = False
    """A time-out truncates the episode (bootstrapped by PPO) rather than terminating it."""


@dataclass(frozen=True)
class CommandTermCfg(TermCfg):
    """A command: what the policy is asked to do, owned by one term (as mjlab's command manager).

    ``func`` is a class built once as ``cls(env, **params)``; it provides ``reset(env_ids)`` (new
    episodes: resample the command, and it may write the worlds' start state into
    ``env.reset_qpos``/``reset_qvel``/``reset_ctrl``) and ``step(dt)`` (after each physics step:
    move the command on). It may publish tensors in ``env.commands`` for other terms to read."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check(isinstance(self.func, type), f"A command term must be a class, got {self.func!r}.")


@dataclass(frozen=True)
class EventTermCfg(TermCfg):
    mode: Literal["startup", "reset", "interval"] = "reset"
    """When the event runs: once at construction, at every reset of a world, or every interval_s."""
    interval_s: float | tuple[float, float] | None = None
    """Seconds between runs of an interval event; a (low, high) pair draws each world's next
    interval uniformly (e.g. pushes every 1-3 s)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check(
            self.mode in ("startup", "reset", "interval"),
            f"Event mode must be one of 'startup', 'reset', 'interval', got {self.mode!r}.",
        )
        check(
            (self.mode == "interval") == (self.interval_s is not None),
            "Event interval_s must be set exactly when mode is 'interval'.",
        )
        if isinstance(self.interval_s, tuple):
            check(
                len(self.interval_s) == 2 and 0 < self.interval_s[0] <= self.interval_s[1],
                f"interval_s as a range must be (low, high) with 0 < low <= high, got {self.interval_s}.",
            )
        else:
            check(self.interval_s is None or self.interval_s > 0, f"interval_s must be > 0, got {self.interval_s}.")


ACTION_MODES = ("offset", "delta", "relative", "reference")


@dataclass(frozen=True)
class ActionCfg:
    """Joint position targets for PD position actuators, clipped to the actuators' control ranges.

    ``offset``: ctrl = default + scale * action. ``delta``: ctrl = previous ctrl + scale * action
    (increments; the targets start at the reset state's ctrl each episode). ``relative``: ctrl =
    the joint's *current* position + scale * action (the DragMesh-2 reference's control: the target
    never runs ahead of the joint, so against a stop the force is kp x scale x |a| up to the effort
    limit, and a=0 exerts none; nothing winds up). ``relative`` needs joint-transmission actuators.
    ``reference``: ctrl = the reference's joint positions now + scale * action (corrections to a
    reference motion; a=0 replays it through the PD servos): the command term named ``reference_command``
    gives them (``action_reference() -> (N, A)`` float64, in action order).
    """

    scale: float | tuple[float, ...] = 0.5
    """Radians (or metres) of target offset (or increment) per unit action: one for every actuator,
    or one per driven actuator in action order (e.g. mjlab's 0.25 x effort / stiffness per joint)."""
    clip: float | None = None
    """Clip raw actions to [-clip, clip] before scaling, when set."""
    saturate: bool = False
    """Keep (for the action-rate term and the last-action observation) the action the actuators'
    control ranges let through, ``(clip(base + scale * a, ctrl range) - base) / scale``, instead of
    the raw one. The dynamics are the same either way (the targets are clipped to the range); what
    changes is that an action far past a joint's range no longer costs its square: on the wipe, a
    policy's rare actions of up to 89 (healthy p99.9: 3-7) made the action-rate penalty 1000x its
    usual size, and the value loss blew up to 1e5-2e6 (docs/results/tracking_recipe/)."""
    mode: Literal["offset", "delta", "relative", "reference"] = "offset"
    reference_command: str = "motion"
    """The command term whose ``action_reference()`` the ``reference`` mode adds the actions to."""

    def __post_init__(self) -> None:
        scales = self.scale if isinstance(self.scale, tuple) else (self.scale,)
        check(len(scales) > 0 and all(s > 0 for s in scales), f"actions.scale must be > 0, got {self.scale}.")
        check(self.clip is None or self.clip > 0, f"actions.clip must be > 0, got {self.clip}.")
        check(self.mode in ACTION_MODES, f"actions.mode must be one of {ACTION_MODES}, got {self.mode!r}.")


@dataclass(frozen=True)
class EnvCfg:
    scene: Callable[[], Scene]
    """Builds the scene (called once per env)."""
    sim: SimCfg = field(default_factory=SimCfg)
    episode_length_s: float = 5.0
    """Episode length in seconds; the env times out after it."""
    actions: ActionCfg = field(default_factory=ActionCfg)
    observations: Mapping[str, ObsGroupCfg] = field(default_factory=dict)
    rewards: Mapping[str, RewardTermCfg] = field(default_factory=dict)
    terminations: Mapping[str, TerminationTermCfg] = field(default_factory=dict)
    events: Mapping[str, EventTermCfg] = field(default_factory=dict)
    commands: Mapping[str, CommandTermCfg] = field(default_factory=dict)
    """Command terms by name (``envs.managers.CommandManager``); reset before the reset events."""
    seed: int = 0
    """Seeds the env's torch generator."""
    reward_per_second: bool = True
    """True: reward = sum of weight x term x control period (weights are rates, as in legged-gym).
    False: sum of weight x term per step (weights are per-step values, as some studies state them)."""
    mirror: MirrorCfg | None = None
    """The task's left-right mirror of its observations and actions (``envs.symmetry``), which PPO's
    symmetry augmentation needs (``TrainCfg.symmetry``); None: the task declares none."""

    def __post_init__(self) -> None:
        check(self.episode_length_s > 0, f"episode_length_s must be > 0, got {self.episode_length_s}.")
        check(
            "actor" in self.observations, f"observations must have an 'actor' group; got {sorted(self.observations)}."
        )
