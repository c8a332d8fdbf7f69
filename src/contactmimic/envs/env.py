"""The batched env: the rsl_rl ``VecEnv`` contract over a physics backend and four term managers.

One control step: actions -> PD targets -> ``decimation`` physics substeps -> commands -> interval
events -> terminations -> rewards -> resets of finished (and diverged) worlds (commands, then reset
events) -> observations. Contact is
decoded from the bulk ``sensordata`` at most once per step, on first use (``env.contact``).
"""

from __future__ import annotations

import logging
import math

import mujoco
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from contactmimic.contact.sensor import ContactSensor, ContactState
from contactmimic.envs.config import EnvCfg
from contactmimic.envs.managers import (
    CommandManager,
    EventManager,
    ObservationManager,
    RewardManager,
    TerminationManager,
)
from contactmimic.envs.symmetry import EnvMirror
from contactmimic.errors import ConfigError, unknown_name
from contactmimic.sim import make_backend
from contactmimic.sim.spec import SensorIndex

log = logging.getLogger(__name__)
_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


class ContactEnv(VecEnv):
    """``cfg.sim.num_envs`` worlds of ``cfg.scene()``, driven by joint position targets."""

    def __init__(self, cfg: EnvCfg) -> None:
        self.cfg = cfg
        if cfg.sim.torch_threads is not None:
            torch.set_num_threads(cfg.sim.torch_threads)
        self.scene = cfg.scene()
        self.sim = make_backend(self.scene.model, cfg.sim)
        self.model = self.sim.model
        self.num_envs = cfg.sim.num_envs
        self.device = self.sim.device
        self.step_dt = self.sim.step_dt
        self.sensors = SensorIndex(self.model)
        self.contact_sensor = (
            ContactSensor(self.model, self.scene.contact, device=self.device) if self.scene.contact else None
        )
        self.generator = torch.Generator(device=self.device).manual_seed(cfg.seed)

        self.actuator_ids = self._resolve_actuators(self.scene.actuators)
        self.num_actions = len(self.actuator_ids)
        key = 0 if self.model.nkey else None
        self.default_qpos = torch.as_tensor(
            self.model.key_qpos[0] if key is not None else self.model.qpos0, device=self.device
        ).clone()
        self.default_ctrl = torch.zeros(self.model.nu, dtype=torch.float64, device=self.device)
        if key is not None:
            self.default_ctrl[:] = torch.as_tensor(self.model.key_ctrl[0], device=self.device)
        ctrlrange = torch.as_tensor(self.model.actuator_ctrlrange[self.actuator_ids.numpy()], device=self.device)
        limited = torch.as_tensor(self.model.actuator_ctrllimited[self.actuator_ids.numpy()], device=self.device).bool()
        inf = torch.full_like(ctrlrange[:, 0], math.inf)
        self._ctrl_low = torch.where(limited, ctrlrange[:, 0], -inf)
        self._ctrl_high = torch.where(limited, ctrlrange[:, 1], inf)

        scale = cfg.actions.scale
        if isinstance(scale, tuple) and len(scale) != self.num_actions:
            raise ConfigError(
                f"actions.scale has {len(scale)} values for {self.num_actions} actions; give one "
                "value, or one per driven actuator in action order."
            )
        self.action_scale = torch.as_tensor(scale, dtype=torch.float64, device=self.device).expand(self.num_actions)
        """(A,) target offset (or increment) per unit action, per actuator."""
        self._joint_qpos_adr = self._actuated_qpos_addresses() if cfg.actions.mode == "relative" else None
        self.max_episode_length = math.ceil(cfg.episode_length_s / self.step_dt)
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self.common_step_counter = 0
        """Control steps taken since the env was built (or since the training it continues began):
        what reward curricula count (``RewardTermCfg.ramp``)."""
        self.actions = torch.zeros(self.num_envs, self.num_actions, device=self.device)
        self.targets = self.default_ctrl[self.actuator_ids].repeat(self.num_envs, 1)
        """(N, A) float64 the PD targets of the driven actuators after the last action."""
        self.prev_actions = torch.zeros_like(self.actions)
        self.commands: dict[str, torch.Tensor] = {}
        """Task commands by name, e.g. ``contact`` (N, B, P) bool; published by command terms."""
        self.reset_qpos = torch.zeros(0, self.model.nq, dtype=torch.float64, device=self.device)
        """During reset events: (n, nq) initial qpos of the worlds being reset; events may edit it."""
        self.reset_qvel = torch.zeros(0, self.model.nv, dtype=torch.float64, device=self.device)
        self.reset_ctrl = torch.zeros(0, self.model.nu, dtype=torch.float64, device=self.device)
        """During reset events: (n, nu) initial ctrl (PD targets) of the worlds being reset."""
        self.sensordata = torch.zeros(self.num_envs, self.model.nsensordata, device=self.device)
        """(N, nsensordata) float32 copy of the backend's sensordata, refreshed after every step and reset:
        terms read this, so each step converts once rather than once per term."""
        self.sensor_version = 0
        """Counts refreshes of ``sensordata`` (after every step and reset): a cache key for terms."""
        self._contact: ContactState | None = None
        self._mirror: EnvMirror | None = None
        self._diverged_total = 0
        self.log_providers: list = []
        """Zero-argument callables whose dicts join ``extras["log"]`` on steps with resets (terms
        register them, e.g. the motion reference's augmentation counts)."""

        self.command_manager = CommandManager(self, dict(cfg.commands))
        self.event_manager = EventManager(self, dict(cfg.events))
        self.observation_manager = ObservationManager(self, dict(cfg.observations))
        self.reward_manager = RewardManager(self, dict(cfg.rewards))
        self.termination_manager = TerminationManager(self, dict(cfg.terminations))
        all_ids = torch.arange(self.num_envs, device=self.device)
        self.event_manager.apply("startup", all_ids)
        self._reset_worlds(all_ids)
        self._obs = self.observation_manager.compute()

    # -- name resolution --------------------------------------------------------------------------

    def _resolve_actuators(self, names: tuple[str, ...]) -> torch.Tensor:
        valid = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(self.model.nu)]
        if not names:
            return torch.arange(self.model.nu)
        for name in names:
            if name not in valid:
                raise unknown_name("actuator", name, valid)
        return torch.tensor([valid.index(n) for n in names])

    def _actuated_qpos_addresses(self) -> torch.Tensor:
        """(A,) qpos address of each driven actuator's joint (``relative`` actions read them)."""
        adr = []
        for i in self.actuator_ids.tolist():
            joint = int(self.model.actuator_trnid[i, 0])
            is_joint = int(self.model.actuator_trntype[i]) == int(mujoco.mjtTrn.mjTRN_JOINT)
            if not is_joint or int(self.model.jnt_type[joint]) not in _SCALAR_JOINTS:
                name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
                raise ConfigError(f"actions.mode 'relative' needs hinge or slide joint actuators; {name!r} is not one.")
            adr.append(int(self.model.jnt_qposadr[joint]))
        return torch.tensor(adr)

    def target_base(self) -> torch.Tensor:
        """(N, A) float64 what an action is added to: the default ctrl (``offset``), the last targets
        (``delta``), the driven joints' current positions (``relative``) or the reference's joint
        positions at each world's clock (``reference``, from the command term that owns the reference)."""
        mode = self.cfg.actions.mode
        if mode == "delta":
            return self.targets
        if mode == "reference":
            return self.command_manager.term(self.cfg.actions.reference_command).action_reference()
        if mode == "relative":
            return self.sim.qpos[:, self._joint_qpos_adr].to(torch.float64)
        return self.default_ctrl[self.actuator_ids].expand(self.num_envs, -1)

    def actions_toward(self, targets: torch.Tensor) -> torch.Tensor:
        """(N, A) the actions that move the PD targets toward ``targets`` (N, A) as far as the
        action limit allows, in this env's action mode: how scripted controllers drive the env."""
        limit = self.cfg.actions.clip if self.cfg.actions.clip is not None else 1.0
        return ((targets.double() - self.target_base()) / self.action_scale).clamp(-limit, limit).float()

    def sensor(self, name: str) -> torch.Tensor:
        """(N, dim) the current output of one named sensor."""
        return self.sensordata[:, self.sensors.slice(name)]

    @property
    def mirror(self) -> EnvMirror:
        """The left-right mirror of this env's observation groups and actions (``envs.symmetry``)."""
        if self.cfg.mirror is None:
            raise ConfigError(
                "symmetry: this task declares no mirror of its observations and actions (EnvCfg.mirror); "
                "train it without symmetry."
            )
        if self._mirror is None:  # built on first use: the layout is known once observations were computed
            self._mirror = EnvMirror(self, self.cfg.mirror)
        return self._mirror

    @property
    def contact(self) -> ContactState:
        """Contact labels, forces and distances ``(N, B, P)`` now (decoded once per step)."""
        if self.contact_sensor is None:
            raise ConfigError("This env's scene declares no contact bodies or parts (Scene.contact is None).")
        if self._contact is None:
            self._contact = self.contact_sensor.read(self.sensordata)
        return self._contact

    # -- the VecEnv contract ----------------------------------------------------------------------

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        if actions.shape != (self.num_envs, self.num_actions):
            raise ConfigError(
                f"step: actions must have shape ({self.num_envs}, {self.num_actions}), got {tuple(actions.shape)}."
            )
        actions = actions.to(self.device, torch.float32)
        if not bool(torch.isfinite(actions).all()):
            bad = torch.nonzero(~torch.isfinite(actions).all(dim=1)).flatten().tolist()
            raise ConfigError(f"step: actions are NaN or infinite in worlds {bad[:8]}; the policy diverged.")
        if self.cfg.actions.clip is not None:
            actions = actions.clamp(-self.cfg.actions.clip, self.cfg.actions.clip)
        base = self.target_base()
        targets = base + self.action_scale * actions.double()
        self.targets = torch.maximum(torch.minimum(targets, self._ctrl_high), self._ctrl_low)
        if self.cfg.actions.saturate:
            actions = ((self.targets - base) / self.action_scale).float()
        self.prev_actions = self.actions
        self.actions = actions
        self.sim.ctrl[:, self.actuator_ids] = self.targets.to(self.sim.ctrl.dtype)

        diverged = self.sim.step().to(self.device)
        self.sensordata.copy_(self.sim.sensordata)
        self.sensor_version += 1
        self._contact = None
        self.episode_length_buf += 1
        self.common_step_counter += 1
        self.command_manager.step(self.step_dt)
        self.event_manager.step(self.step_dt)
        terminated, time_outs = self.termination_manager.compute()
        time_outs |= self.episode_length_buf >= self.max_episode_length
        rewards = self.reward_manager.compute(self.step_dt if self.cfg.reward_per_second else 1.0)
        num_diverged = int(diverged.sum())
        if num_diverged:
            rewards[diverged] = 0.0
            terminated |= diverged
            time_outs &= ~diverged
        dones = terminated | time_outs

        self._diverged_total += num_diverged
        extras: dict = {
            "time_outs": time_outs,
            "log": {
                "Sim/diverged_resets": float(num_diverged),
                "Sim/diverged_resets_total": float(self._diverged_total),
            },
        }
        reset_ids = torch.nonzero(dones).flatten()
        if reset_ids.numel():
            extras["log"].update(self.reward_manager.reset(reset_ids, self.cfg.episode_length_s))
            extras["log"].update(self.termination_manager.reset(reset_ids))
            self._reset_worlds(reset_ids)
            for provider in self.log_providers:
                extras["log"].update(provider())
            self.observation_manager.reset(reset_ids)
        self._obs = self.observation_manager.compute(reset_ids)
        return self._obs, rewards, dones, extras

    def reset(self, env_ids: torch.Tensor | None = None) -> TensorDict:
        """Start new episodes in ``env_ids`` (None: every world) and return the observations.

        What evaluation needs to begin from a known state: the worlds get their default state and
        the reset events, every stateful term forgets them (their episode sums are dropped, not
        logged), and their observation histories start afresh from this frame."""
        if env_ids is None:
            env_ids = torch.arange(self.num_envs, device=self.device)
        self.reward_manager.reset(env_ids, self.cfg.episode_length_s)
        self.termination_manager.reset(env_ids)
        self._reset_worlds(env_ids)
        self.observation_manager.reset(env_ids)
        self._obs = self.observation_manager.compute(env_ids)
        return self._obs

    def _reset_worlds(self, env_ids: torch.Tensor) -> None:
        """Start new episodes in ``env_ids``: default state, then reset events, then the backend."""
        n = env_ids.numel()
        self.reset_qpos = self.default_qpos.unsqueeze(0).repeat(n, 1)
        self.reset_qvel = torch.zeros(n, self.model.nv, dtype=torch.float64, device=self.device)
        self.reset_ctrl = self.default_ctrl.unsqueeze(0).repeat(n, 1)
        self.command_manager.reset(env_ids)
        self.event_manager.apply("reset", env_ids)
        self.sim.reset(env_ids, qpos=self.reset_qpos, qvel=self.reset_qvel, ctrl=self.reset_ctrl)
        self.targets[env_ids] = self.reset_ctrl[:, self.actuator_ids]
        self.sensordata.copy_(self.sim.sensordata)
        self.sensor_version += 1
        self._contact = None
        self.episode_length_buf[env_ids] = 0
        self.actions[env_ids] = 0.0
        self.prev_actions[env_ids] = 0.0

    def refresh_observations(self) -> TensorDict:
        """Compute the observations again from the current state and commands (after a tool changed
        a command between steps, so the policy's next action sees it); returns them."""
        self._obs = self.observation_manager.compute()
        return self._obs

    def sync_sensors(self) -> None:
        """Read the backend's sensordata again (after writing the backend's state by hand, as tests
        and tools do); caches keyed on ``sensor_version`` then recompute."""
        self.sensordata.copy_(self.sim.sensordata)
        self.sensor_version += 1
        self._contact = None

    def state_dict(self) -> dict:
        """State that outlives episodes and that a resumed training needs (the command terms', such
        as the tracking task's start sampler); saved in every checkpoint by ``rl.runner``."""
        return {"commands": self.command_manager.state_dict(), "common_step_counter": self.common_step_counter}

    def load_state_dict(self, state: dict) -> None:
        self.command_manager.load_state_dict(state.get("commands", {}))
        self.common_step_counter = int(state.get("common_step_counter", 0))

    def close(self) -> None:
        self.sim.close()
