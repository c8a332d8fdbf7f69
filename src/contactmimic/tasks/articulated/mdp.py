"""Terms of the articulated-object opening task (DragMesh-2): handle geometry, opening progress,
detachment and success. Each resolves its sensors once; stateful ones reset per world."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import torch

from contactmimic.errors import ConfigError
from contactmimic.sim import names as sensor_names
from contactmimic.sim.backend import WorldParam


def _cols(env: Any, names: Sequence[str]) -> torch.Tensor:
    return env.sensors.columns(list(names))


class SitePose:
    """(N, 7) world position and wxyz orientation of a site, from its frame sensors."""

    def __init__(self, env: Any, site: str) -> None:
        self._cols = _cols(env, [sensor_names.framepos(site), sensor_names.framequat(site)])

    def __call__(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._cols]


class PalmToHandle:
    """(N, 4) the vector from the palm site to the handle site (world frame, m) and its length."""

    def __init__(self, env: Any, palm_site: str, handle_site: str) -> None:
        self._palm = _cols(env, [sensor_names.framepos(palm_site)])
        self._handle = _cols(env, [sensor_names.framepos(handle_site)])

    def vector(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._handle] - env.sensordata[:, self._palm]

    def __call__(self, env: Any) -> torch.Tensor:
        v = self.vector(env)
        return torch.cat([v, torch.linalg.vector_norm(v, dim=1, keepdim=True)], dim=1)


def palm_handle_distance(env: Any, palm: PalmToHandle) -> torch.Tensor:
    return torch.linalg.vector_norm(palm.vector(env), dim=1)


class PartOpening:
    """The part joint's value q (m or rad) and its normalized opening q / ``opening``."""

    def __init__(self, env: Any, joint: str, opening: float) -> None:
        if not opening > 0:
            raise ConfigError(f"PartOpening: opening must be > 0, got {opening}.")
        self._q = _cols(env, [sensor_names.jointpos(joint)])
        self._qd = _cols(env, [sensor_names.jointvel(joint)])
        self.opening = opening

    def q(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._q[0]]

    def qd(self, env: Any) -> torch.Tensor:
        return env.sensordata[:, self._qd[0]]


class OpeningFeatures(PartOpening):
    """(N, 3) task features: normalized progress q/opening, remaining (opening - q), and the scale
    (the scripted opening itself, m or rad), so one policy can serve parts of different sizes."""

    def __call__(self, env: Any) -> torch.Tensor:
        q = self.q(env)
        return torch.stack([q / self.opening, self.opening - q, torch.full_like(q, self.opening)], dim=1)


class PartState(PartOpening):
    """(N, 2) the part joint's value and velocity."""

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.stack([self.q(env), self.qd(env)], dim=1)


class TrackingError:
    """(N, J) PD tracking error: the driven joints' targets minus their positions."""

    def __init__(self, env: Any, joints: Sequence[str]) -> None:
        if len(joints) != env.num_actions:
            raise ConfigError(f"TrackingError needs one joint per action ({env.num_actions}), got {len(joints)}.")
        self._cols = _cols(env, [sensor_names.jointpos(j) for j in joints])

    def __call__(self, env: Any) -> torch.Tensor:
        return (env.targets - env.sensordata[:, self._cols].double()).float()


class JointDampingScale:
    """(N, 1) the joint's damping in each world over its nominal value (a privileged critic input)."""

    def __init__(self, env: Any, joint: str) -> None:
        jid = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if jid < 0:
            raise ConfigError(f"JointDampingScale: no joint {joint!r}.")
        self._dof = int(env.model.jnt_dofadr[jid])
        nominal = float(env.model.dof_damping[self._dof])
        self._nominal = nominal if nominal > 0 else 1.0

    def __call__(self, env: Any) -> torch.Tensor:
        return (env.sim.get_param(WorldParam.JOINT_DAMPING)[:, self._dof : self._dof + 1] / self._nominal).float()


class PicaTargets:
    """(N, 4) PICA's targets over the last ``window`` steps: the part's normalized opening gained
    over the window, the largest palm-handle distance, 1 if that exceeded the detachment threshold
    else 0, and the mean |PD tracking error| of the hand. A target group, never a policy input."""

    def __init__(
        self,
        env: Any,
        joint: str,
        opening: float,
        palm_site: str,
        handle_site: str,
        joints: Sequence[str],
        window: int = 5,
        detach_threshold: float = 0.10,
    ) -> None:
        from contactmimic.envs.mdp.window import RecentWindow

        self._part = PartOpening(env, joint, opening)
        self._palm = PalmToHandle(env, palm_site, handle_site)
        self._tracking = TrackingError(env, joints)
        self._threshold = detach_threshold
        self._window = RecentWindow(env.num_envs, window, 3, env.device)

    def __call__(self, env: Any) -> torch.Tensor:
        now = torch.stack(
            [
                self._part.q(env) / self._part.opening,
                palm_handle_distance(env, self._palm),
                self._tracking(env).abs().mean(dim=1),
            ],
            dim=1,
        )
        w = self._window.push(now)  # (N, K, 3)
        max_distance = w[:, :, 1].amax(dim=1)
        return torch.stack(
            [w[:, -1, 0] - w[:, 0, 0], max_distance, (max_distance > self._threshold).float(), w[:, :, 2].mean(dim=1)],
            dim=1,
        )

    def reset(self, env_ids: torch.Tensor) -> None:
        self._window.reset(env_ids)


# -- rewards ------------------------------------------------------------------------------------


class HandleApproach(PalmToHandle):
    """-a d + b exp(-c d) of the palm-handle distance d: pulls the palm to the handle (a = 0.25,
    b = 0.10, c = 5 in the study)."""

    def __init__(
        self,
        env: Any,
        palm_site: str,
        handle_site: str,
        linear: float = 0.25,
        bonus: float = 0.10,
        sharpness: float = 5.0,
    ) -> None:
        super().__init__(env, palm_site, handle_site)
        self._a, self._b, self._c = linear, bonus, sharpness

    def __call__(self, env: Any) -> torch.Tensor:
        d = torch.linalg.vector_norm(self.vector(env), dim=1)
        return -self._a * d + self._b * torch.exp(-self._c * d)


class HandleDistancePenalty(PalmToHandle):
    """relu(d - ``free``)^2 of the palm-handle distance d (m): the reference's contact-distance term
    (weight -0.5, free distance 0.08 m), zero while the hand holds the handle (d is about 0.037 m at
    the reference grasp) and growing as it drifts toward the 0.10 m detachment."""

    def __init__(self, env: Any, palm_site: str, handle_site: str, free: float = 0.08) -> None:
        super().__init__(env, palm_site, handle_site)
        self._free = free

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.relu(torch.linalg.vector_norm(self.vector(env), dim=1) - self._free).square()


class OpeningProgress(PartOpening):
    """Normalized opening gained since the last step (negative when the part closes)."""

    def __init__(self, env: Any, joint: str, opening: float) -> None:
        super().__init__(env, joint, opening)
        self._last = torch.full((env.num_envs,), math.nan, device=env.device)

    def __call__(self, env: Any) -> torch.Tensor:
        now = self.q(env) / self.opening
        last = torch.where(torch.isnan(self._last), now, self._last)
        self._last = now.clone()
        return now - last

    def reset(self, env_ids: torch.Tensor) -> None:
        self._last[env_ids] = math.nan  # the next step measures from the new episode's start


def termination_flag(env: Any, name: str) -> torch.Tensor:
    """1 where termination term ``name`` fired this step (for terminal bonuses and penalties)."""
    return env.termination_manager.value(name).float()


# -- terminations -------------------------------------------------------------------------------


class Detached(PalmToHandle):
    """The palm-handle distance exceeds ``threshold`` after the palm has been within it once this
    episode (so an episode that starts away from the handle is not ended before it gets there)."""

    def __init__(self, env: Any, palm_site: str, handle_site: str, threshold: float = 0.10) -> None:
        super().__init__(env, palm_site, handle_site)
        if not threshold > 0:
            raise ConfigError(f"Detached: threshold must be > 0, got {threshold}.")
        self.threshold = threshold
        self.was_near = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)

    def __call__(self, env: Any) -> torch.Tensor:
        d = torch.linalg.vector_norm(self.vector(env), dim=1)
        near = d <= self.threshold
        detached = self.was_near & ~near
        self.was_near |= near
        return detached

    def reset(self, env_ids: torch.Tensor) -> None:
        self.was_near[env_ids] = False


class OpeningReached(PartOpening):
    """The part has passed ``threshold`` (m or rad) of its joint: success by either definition
    (half the demo's opening, or half the joint range), depending on the threshold given."""

    def __init__(self, env: Any, joint: str, threshold: float) -> None:
        super().__init__(env, joint, opening=max(threshold, 1e-9))
        self.threshold = threshold

    def __call__(self, env: Any) -> torch.Tensor:
        return self.q(env) >= self.threshold
