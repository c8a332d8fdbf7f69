"""Reward terms: each returns (N,); the reward manager multiplies by weight and control period."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import torch

from contactmimic.errors import ConfigError, unknown_name
from contactmimic.sim import names as sensor_names


def alive(env: Any) -> torch.Tensor:
    """1 per step survived."""
    return torch.ones(env.num_envs, device=env.device)


def action_l2(env: Any) -> torch.Tensor:
    """Squared norm of the action."""
    return env.actions.square().sum(dim=1)


def action_mean_square(env: Any) -> torch.Tensor:
    """Mean over the action's components of its square (the DragMesh-2 reference's action penalty:
    a mean, so its weight does not grow with the hand's 51 DoF)."""
    return env.actions.square().mean(dim=1)


def action_rate_l2(env: Any) -> torch.Tensor:
    """Squared norm of the change of action since the last step."""
    return (env.actions - env.prev_actions).square().sum(dim=1)


class JointPosLimits:
    """Sum over joints of how far each is inside the outer ``margin`` fraction of its range (0 when
    comfortably inside): penalizes approaching the limits, not just crossing them."""

    def __init__(self, env: Any, joints: Sequence[str], margin: float = 0.1) -> None:
        if not 0.0 <= margin < 0.5:
            raise ConfigError(f"JointPosLimits.margin must be in [0, 0.5), got {margin}.")
        model = env.model
        valid = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)]
        ids = []
        for joint in joints:
            if joint not in valid:
                raise unknown_name("joint", joint, valid)
            jid = valid.index(joint)
            if not model.jnt_limited[jid]:
                raise ConfigError(f"JointPosLimits: joint {joint!r} has no range.")
            ids.append(jid)
        low, high = torch.as_tensor(model.jnt_range[ids], dtype=torch.float32, device=env.device).T
        width = high - low
        self._soft_low, self._soft_high = low + margin * width, high - margin * width
        self._cols = env.sensors.columns([sensor_names.jointpos(j) for j in joints])

    def __call__(self, env: Any) -> torch.Tensor:
        q = env.sensordata[:, self._cols]
        below = (self._soft_low - q).clamp_min(0.0)
        above = (q - self._soft_high).clamp_min(0.0)
        return (below + above).sum(dim=1)


class ActuatorForceL2:
    """Squared norm of actuator forces, from ``actuatorfrc`` sensors."""

    def __init__(self, env: Any, actuators: Sequence[str]) -> None:
        self._cols = env.sensors.columns([sensor_names.actuatorfrc(a) for a in actuators])

    def __call__(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._cols].square().sum(dim=1)


def _command(env: Any, name: str) -> torch.Tensor:
    if name not in env.commands:
        raise ConfigError(f"No command {name!r}; commands set by events: {sorted(env.commands)}.")
    return env.commands[name]


def contact_command_match(env: Any, command: str = "contact") -> torch.Tensor:
    """Fraction of (body, part) pairs whose measured contact equals the command, in [0, 1]."""
    cmd = _command(env, command)
    return (env.contact.labels == cmd).float().flatten(1).mean(dim=1)


def contact_force_tracking(env: Any, target_force: float, sigma: float, command: str = "contact") -> torch.Tensor:
    """Mean over commanded pairs of exp(-((F - target) / sigma)^2): press as hard as asked, where asked.
    Worlds with no commanded pair get 0."""
    if sigma <= 0:
        raise ConfigError(f"contact_force_tracking.sigma must be > 0, got {sigma}.")
    cmd = _command(env, command).flatten(1)
    score = torch.exp(-((env.contact.forces.flatten(1) - target_force) / sigma).square())
    return (score * cmd).sum(dim=1) / cmd.sum(dim=1).clamp_min(1)
