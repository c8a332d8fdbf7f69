"""Observation terms: each returns (N, D), read from sensors (joint, frame, contact) or env buffers."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import torch

from contactmimic.errors import ConfigError, unknown_name


class _SensorTerm:
    """Gathers the columns of named sensors ``<kind>:<name>`` once resolved; subclasses pick the kind."""

    kind = ""

    def __init__(self, env: Any, names: Sequence[str]) -> None:
        if not names:
            raise ConfigError(f"{type(self).__name__} needs at least one name.")
        valid = [s.split(":", 1)[1] for s in env.sensors.names if s.startswith(self.kind + ":")]
        for name in names:
            if name not in valid:
                raise unknown_name(f"{self.kind} sensor target", name, valid)
        self._cols = env.sensors.columns([f"{self.kind}:{n}" for n in names])

    def __call__(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._cols]


class JointPos(_SensorTerm):
    """(N, J) joint positions relative to the default pose, from ``jointpos`` sensors."""

    kind = "jointpos"

    def __init__(self, env: Any, joints: Sequence[str]) -> None:
        super().__init__(env, joints)
        adr = [int(env.model.jnt_qposadr[mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in joints]
        self._default = env.default_qpos[adr].float()

    def __call__(self, env: Any) -> torch.Tensor:
        return super().__call__(env) - self._default


class JointVel(_SensorTerm):
    """(N, J) joint velocities from ``jointvel`` sensors."""

    kind = "jointvel"

    def __init__(self, env: Any, joints: Sequence[str]) -> None:
        super().__init__(env, joints)


class BodyPosition(_SensorTerm):
    """(N, 3 * len(bodies)) world positions of bodies from ``framepos`` sensors, minus ``origin``."""

    kind = "framepos"

    def __init__(self, env: Any, bodies: Sequence[str], origin: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        super().__init__(env, bodies)
        self._origin = torch.as_tensor(origin, dtype=torch.float32, device=env.device).repeat(len(bodies))

    def __call__(self, env: Any) -> torch.Tensor:
        return super().__call__(env) - self._origin


def last_action(env: Any) -> torch.Tensor:
    """(N, A) the action applied in the last step."""
    return env.actions


def contact_labels(env: Any) -> torch.Tensor:
    """(N, B * P) measured contact labels as 0/1."""
    return env.contact.labels.flatten(1).float()


def contact_forces(env: Any, scale: float = 1.0) -> torch.Tensor:
    """(N, B * P) contact force norms (N) times ``scale``."""
    return env.contact.forces.flatten(1) * scale


def contact_distances(env: Any) -> torch.Tensor:
    """(N, B * P) surface distances (m), clipped at the cutoff."""
    return env.contact.distances.flatten(1)


def contact_command(env: Any, name: str = "contact") -> torch.Tensor:
    """(N, B * P) the commanded contact labels as 0/1."""
    if name not in env.commands:
        raise ConfigError(f"No command {name!r}; commands set by events: {sorted(env.commands)}.")
    return env.commands[name].flatten(1).float()
