"""Event terms ``term(env, env_ids)``: initial-state randomization, per-world physics parameters,
and command sampling. Reset events edit ``env.reset_qpos/reset_qvel`` before the backend resets."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import torch

from contactmimic.errors import ConfigError, unknown_name
from contactmimic.sim.backend import WorldParam


def _uniform(env: Any, shape: tuple[int, ...], low: float, high: float) -> torch.Tensor:
    return low + (high - low) * torch.rand(shape, generator=env.generator, dtype=torch.float64, device=env.device)


def _ids(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int, names: Sequence[str], kind: str) -> list[int]:
    valid = [mujoco.mj_id2name(model, objtype, i) for i in range(count)]
    out = []
    for name in names:
        if name not in valid:
            raise unknown_name(kind, name, [v for v in valid if v])
        out.append(valid.index(name))
    return out


class ResetJointsUniform:
    """Offsets the initial position of hinge/slide ``joints`` by U(low, high)."""

    def __init__(self, env: Any, joints: Sequence[str], low: float, high: float) -> None:
        if low > high:
            raise ConfigError(f"ResetJointsUniform: low {low} > high {high}.")
        jids = _ids(env.model, mujoco.mjtObj.mjOBJ_JOINT, env.model.njnt, joints, "joint")
        self._adr = torch.as_tensor([int(env.model.jnt_qposadr[j]) for j in jids])
        self._low, self._high = low, high

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        offsets = _uniform(env, (env_ids.numel(), len(self._adr)), self._low, self._high)
        env.reset_qpos[:, self._adr] += offsets


_PARAM_OBJECTS = {
    WorldParam.JOINT_DAMPING: "joint",
    WorldParam.JOINT_FRICTIONLOSS: "joint",
    WorldParam.JOINT_ARMATURE: "joint",
    WorldParam.GEOM_FRICTION: "geom",
    WorldParam.BODY_MASS: "body",
    WorldParam.BODY_INERTIA: "body",
}


class RandomizeParam:
    """Sets ``param`` of the named objects to nominal x U(low, high) (``operation="scale"``) or to
    U(low, high) itself (``"set"``, for parameters whose nominal is 0, such as joint friction), per
    world, at each call.

    The nominal value is the compiled model's, so repeated resets do not compound. For joint
    parameters the names are joints (all their DoFs change); for geoms and bodies, their names.
    """

    def __init__(
        self, env: Any, param: str, names: Sequence[str], low: float, high: float, operation: str = "scale"
    ) -> None:
        by_name = {p.name.lower(): p for p in WorldParam}
        if param not in by_name:
            raise unknown_name("world parameter", param, by_name)
        if operation not in ("scale", "set"):
            raise ConfigError(f"RandomizeParam operation must be 'scale' or 'set', got {operation!r}.")
        if not 0 <= low <= high:
            raise ConfigError(f"RandomizeParam: need 0 <= low <= high, got {low}, {high}.")
        self._operation = operation
        self._param = by_name[param]
        model = env.model
        kind = _PARAM_OBJECTS[self._param]
        if kind == "joint":
            jids = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt, names, "joint")
            index = [int(model.jnt_dofadr[j]) for j in jids]  # hinge/slide: one DoF each
        elif kind == "geom":
            index = _ids(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom, names, "geom")
        else:
            index = _ids(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody, names, "body")
        self._index = torch.as_tensor(index)
        self._nominal = torch.as_tensor(getattr(model, self._param.value))[self._index].to(env.device)
        self._low, self._high = low, high

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        n = env_ids.numel()
        scale_shape = (n, len(self._index)) + (1,) * (self._nominal.dim() - 1)
        draw = _uniform(env, scale_shape, self._low, self._high)
        values = (
            self._nominal.unsqueeze(0) * draw
            if self._operation == "scale"
            else draw.expand(n, *self._nominal.shape).clone()
        )
        env.sim.set_param(self._param, values, env_ids=env_ids, index=self._index)


class PushRoot:
    """Interval event: adds a random velocity to the free root of ``joint`` (BeyondMimic's pushes):
    linear (world frame, m/s) U(-linear, linear) per axis, angular (body frame, rad/s)
    U(-angular, angular) per axis, through ``sim.add_velocity``: positions, controls and this
    step's sensor readings stay, the push acts from the next step on."""

    def __init__(
        self,
        env: Any,
        joint: str,
        linear: Sequence[float] = (0.5, 0.5, 0.2),
        angular: Sequence[float] = (0.52, 0.52, 0.78),
    ) -> None:
        jid = _ids(env.model, mujoco.mjtObj.mjOBJ_JOINT, env.model.njnt, [joint], "joint")[0]
        if env.model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_FREE:
            raise ConfigError(f"PushRoot: joint {joint!r} is not a free joint.")
        self._dof = int(env.model.jnt_dofadr[jid])
        self._range = torch.tensor([*linear, *angular], dtype=torch.float64, device=env.device)
        if self._range.numel() != 6 or bool((self._range < 0).any()):
            raise ConfigError(f"PushRoot: linear and angular need 3 non-negative values each, got {linear}, {angular}.")

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        delta = torch.zeros(env_ids.numel(), env.model.nv, dtype=torch.float64, device=env.device)
        push = (
            torch.rand(env_ids.numel(), 6, generator=env.generator, dtype=torch.float64, device=env.device) * 2 - 1
        ) * self._range
        delta[:, self._dof : self._dof + 6] = push
        env.sim.add_velocity(env_ids, delta)


class SampleContactCommand:
    """Samples ``env.commands[name]``: each (body, part) pair commanded with probability ``p``."""

    def __init__(self, env: Any, p: float = 0.5, name: str = "contact") -> None:
        if env.contact_sensor is None:
            raise ConfigError("SampleContactCommand needs a scene with a ContactSpec.")
        if not 0.0 <= p <= 1.0:
            raise ConfigError(f"SampleContactCommand.p must be in [0, 1], got {p}.")
        self._p, self._name = p, name
        shape = (env.num_envs, env.contact_sensor.num_bodies, env.contact_sensor.num_parts)
        env.commands.setdefault(name, torch.zeros(shape, dtype=torch.bool, device=env.device))

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        cmd = env.commands[self._name]
        draw = torch.rand((env_ids.numel(), *cmd.shape[1:]), generator=env.generator, device=env.device) < self._p
        cmd[env_ids] = draw.to(cmd.device)
