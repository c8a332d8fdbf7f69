"""The motion command of the tracking task (as mjlab's ``MotionCommand``): the term that owns the
reference clip, each world's clock and augmentation, starts episodes in the reference state, and
publishes the clip's contact labels as ``env.commands["contact"]``.

``reset(env_ids)`` draws each new episode's start frame (``AdaptiveSampler``: per-bin failure
rate, BeyondMimic; uniform with ``adaptive=None``) and augmentation, and writes the reference state
plus uniform noise on the root and joints into the worlds' initial state (reference-state
initialization); ``step(dt)`` moves every world's clock one frame (worlds stop at their clip's last
frame; worlds standing still stay at frame 0). Terms reach it through ``motion_command(env)``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import torch

from contactmimic.assets.g1.robot import ROOT_JOINT
from contactmimic.assets.props import free_joint_name, prop_of_free_joint
from contactmimic.errors import ConfigError
from contactmimic.motion.augment import NO_AUGMENTATION, REMOVED_OFFSET, AugmentCfg
from contactmimic.motion.augment import command as augment_command
from contactmimic.motion.augment import draw as draw_augmentation
from contactmimic.sim.backend import WorldParam
from contactmimic.tasks.humanoid import clock, start_state
from contactmimic.tasks.humanoid.motion_state import MotionState
from contactmimic.tasks.humanoid.sampling import DEFAULT_ADAPTIVE, AdaptiveCfg, AdaptiveSampler
from contactmimic.tasks.humanoid.tracking import BodyFrames

POSE_NOISE = (0.05, 0.05, 0.01, 0.1, 0.1, 0.2)
"""mjlab's tracking start-pose ranges: x, y, z (m), roll, pitch, yaw (rad)."""
VELOCITY_NOISE = (0.5, 0.5, 0.2, 0.52, 0.52, 0.78)
"""mjlab's tracking start-velocity ranges: linear (m/s), angular (rad/s)."""
MOTION = "motion"
"""The name the tracking task gives its motion command (``EnvCfg.commands``)."""


def motion_command(env: Any) -> MotionCommand:
    """The env's motion command."""
    return env.command_manager.term(MOTION)


class MotionCommand:
    """``clip`` (a MotionClip or a zero-argument factory), its optional ``paired`` clip (same forms),
    the augmentation config, and the reference-state start, uniform noise of mjlab's ranges:
    ``pose_noise`` on the root (x, y, z in m; roll, pitch, yaw in rad, applied in the world frame),
    ``velocity_noise`` on its velocity (linear m/s, angular rad/s, world), ``joint_noise`` (rad) on
    the joints; starts drawn from all but the last ``margin_frames``."""

    def __init__(
        self,
        env: Any,
        clip,
        paired=None,
        augment: AugmentCfg = NO_AUGMENTATION,
        pose_noise: tuple[float, ...] = POSE_NOISE,
        velocity_noise: tuple[float, ...] = VELOCITY_NOISE,
        joint_noise: float = 0.1,
        margin_frames: int = 10,
        adaptive: AdaptiveCfg | None = DEFAULT_ADAPTIVE,
    ) -> None:
        if len(pose_noise) != 6 or len(velocity_noise) != 6:
            raise ConfigError("MotionCommand: pose_noise and velocity_noise take 6 values (x, y, z, roll, pitch, yaw).")
        clip = clip() if callable(clip) else clip
        paired = paired() if callable(paired) else paired
        self.state = MotionState(env, clip, paired, augment)
        """The reference as tensors, each world's frame (``time``) and augmentation."""
        self.frames = BodyFrames(env)
        """The robot's tracked-body frames, read from the sensors."""
        self.clock = 0
        """Counts changes of the worlds' frames (cache key of the per-step tracking geometry)."""
        self.tracking_cache: tuple | None = None
        """((env.sensor_version, clock), TrackingState) of the last ``tracking.tracking_state``."""
        self.robot_frames_cache: tuple | None = None
        """(env.sensor_version, RobotFrameState) of the last ``robot_frames.robot_frames``."""
        m = self.state
        if augment.enabled:  # how often each augmentation was drawn, for the logs
            env.log_providers.append(lambda: {f"Augment/{k}": v for k, v in m.augment_stats.fractions().items()})
        self._contact = None
        if env.contact_sensor is not None:
            shape = (env.num_envs, env.contact_sensor.num_bodies, env.contact_sensor.num_parts)
            if tuple(m.labels.shape[1:]) != shape[1:]:
                raise ConfigError(
                    f"clip labels {tuple(m.labels.shape[1:])} do not match the scene's contact bodies x "
                    f"parts {shape[1:]}."
                )
            self._contact = torch.zeros(shape, dtype=torch.bool, device=env.device)
            env.commands["contact"] = self._contact
        self.contact_override: torch.Tensor | None = None
        """(N, B) int8 or None: a person's contact command per world and body (``set_contact_override``:
        1 on, 0 off, -1 follow the clip), applied over the clip's labels; None in training."""
        self.start_frame: int | None = None
        """Where every new episode starts in its clip (the viewer's "start here"); None: the sampler."""
        self._env = env
        self._compiled = env.device.type == "cpu"
        """Whether the clock and the contact command run as ``clock``'s compiled passes (CPU)."""
        self._pose_noise = torch.tensor(pose_noise, dtype=torch.float64, device=env.device)
        self._velocity_noise = torch.tensor(velocity_noise, dtype=torch.float64, device=env.device)
        self._failed_frames = torch.zeros(0, dtype=torch.long)
        self._resolve_reset(env, joint_noise, margin_frames)
        self.sampler = (
            None
            if adaptive is None
            else AdaptiveSampler(m.num_frames, m.fps, max(m.num_frames - margin_frames, 1), adaptive)
        )

    def _resolve_reset(self, env: Any, joint_noise: float, margin_frames: int) -> None:
        model = env.model
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        root = model.joint(ROOT_JOINT).id
        # free props (``<object>/free``) start at the clip's object pose of the start frame
        names = self.state.object_names
        props = [
            (names.index(prop_of_free_joint(model.joint(j).name)), int(model.jnt_qposadr[j]))
            for j in free
            if j != root and prop_of_free_joint(model.joint(j).name) in names
        ]
        joints = [int(model.actuator_trnid[i, 0]) for i in env.actuator_ids.tolist()]
        long = lambda xs: torch.tensor(xs, dtype=torch.long)  # noqa: E731
        self._start_index = start_state.StartIndex(
            root_q=int(model.jnt_qposadr[root]),
            root_v=int(model.jnt_dofadr[root]),
            joint_q=long([int(model.jnt_qposadr[j]) for j in joints]),
            joint_v=long([int(model.jnt_dofadr[j]) for j in joints]),
            prop_objects=long([o for o, _ in props]),
            prop_q=long([adr for _, adr in props]),
            actuators=env.actuator_ids.to(torch.long).cpu(),
        )
        self._removed_offset = torch.tensor([REMOVED_OFFSET, 0.0, 0.0], dtype=torch.float64, device=env.device)
        self._joint_noise, self._margin = joint_noise, margin_frames
        # fixed props (no free joint): object removal moves their bodies, per world
        fixed = [
            model.body(name).id
            for name in names
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, free_joint_name(name)) < 0
            and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0
        ]
        self._fixed_props = torch.tensor(fixed, dtype=torch.long)
        self._fixed_pos = torch.as_tensor(model.body_pos[fixed], dtype=torch.float64, device=env.device).reshape(
            len(fixed), 3
        )
        self._props_away = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
        """(N,) whether each world's fixed props are at the removed offset now (written only on change)."""

    # -- the command contract ---------------------------------------------------------------------

    def set_time(self, frames: torch.Tensor, env_ids: torch.Tensor | None = None) -> None:
        """Put worlds at ``frames`` of the stacked clips (all worlds when ``env_ids`` is None)."""
        if env_ids is None:
            self.state.time[:] = frames
        else:
            self.state.time[env_ids] = frames
        self.clock += 1
        self._publish()

    def step(self, dt: float) -> None:
        """After the physics: every world's clock moves one frame; the start sampler's failure
        estimate takes one update per step (with the frames where worlds failed since the last)."""
        if self.sampler is not None:
            self.sampler.record(self._failed_frames)
            self._failed_frames = self._failed_frames[:0]
        m = self.state
        if self._compiled:  # the same in one compiled pass (``clock``)
            clock.advance(m.time, m.offset, m.stand_still, m.num_frames)
            self.clock += 1
            self._publish()
            return
        local = (m.local_time + (~m.stand_still).long()).clamp(max=m.num_frames - 1)
        self.set_time(m.offset + local)

    def set_contact_override(self, body: int, mode: int, env_ids: torch.Tensor | None = None) -> None:
        """Command contact body ``body`` on (1: on every part the clip ever puts it on, as
        ``deploy.sim2sim``), off (0) or back to the clip's labels (-1) in ``env_ids`` (all when None),
        from this step on; the published command changes at once."""
        if mode not in (-1, 0, 1):
            raise ConfigError(f"contact override must be 1 (on), 0 (off) or -1 (follow the clip), got {mode!r}.")
        if self._contact is None:
            raise ConfigError("this task has no contact command to override (the keypoint-only baseline).")
        if not 0 <= body < self._contact.shape[1]:
            raise ConfigError(f"contact body index {body} is out of range [0, {self._contact.shape[1]}).")
        if self.contact_override is None:
            self.contact_override = torch.full(self._contact.shape[:2], -1, dtype=torch.int8, device=self._env.device)
        self.contact_override[slice(None) if env_ids is None else env_ids, body] = mode
        self._publish()

    def action_reference(self) -> torch.Tensor:
        """(N, A) float64 the reference's joint positions at each world's frame, in action order: what
        the ``reference`` action mode adds the actions to (``envs.config.ActionCfg``)."""
        m = self.state
        return m.joint_pos[m.time].double()

    def state_dict(self) -> dict:
        """What a resumed training must not lose: the start sampler's failure estimate."""
        return {} if self.sampler is None else {"sampler": self.sampler.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Restore ``state_dict``; an env without a sampler (evaluation from the first frame) ignores it."""
        if self.sampler is not None and "sampler" in state:
            self.sampler.load_state_dict(state["sampler"])

    def reset(self, env_ids: torch.Tensor) -> None:
        """New episodes in ``env_ids``: start frames, augmentations, and the reference start state."""
        env, m = self._env, self.state
        n = env_ids.numel()
        if self.sampler is None:
            local = torch.randint(
                0, max(m.num_frames - self._margin, 1), (n,), generator=env.generator, device=env.device
            )
        else:
            failed = env.termination_manager.terminated[env_ids]
            self._failed_frames = torch.cat([self._failed_frames, m.local_time[env_ids][failed].cpu()])
            local = self.sampler.sample(n, env.generator)
        self._augment(env_ids)
        local = torch.where(m.stand_still[env_ids], 0, local)
        if m.augment.condition is not None:  # an evaluation condition: every episode from the first frame
            local = torch.zeros_like(local)
        if self.start_frame is not None:
            local = torch.full_like(local, min(max(int(self.start_frame), 0), m.num_frames - 1))
        start = m.offset[env_ids] + local
        self.set_time(start, env_ids)
        self._write_start_state(env_ids, start)

    # -- internals --------------------------------------------------------------------------------

    def _publish(self) -> None:
        if self._contact is not None:
            m = self.state
            if self._compiled:
                clock.publish(self._contact, m.labels, m.time, m.offset, m.label_offset, m.flip, m.off)
            else:
                self._contact[:] = augment_command(m.labels, m.label_offset + m.local_time, m.flip, m.off)
            if self.contact_override is not None:
                on = (self.contact_override == 1)[:, :, None] & m.active_pairs[None]
                keep = (self.contact_override == -1)[:, :, None]
                self._contact.copy_((self._contact & keep) | on)

    def _augment(self, env_ids: torch.Tensor) -> None:
        """Draw the worlds' augmentations (``motion.augment``) and set their clip offsets."""
        m = self.state
        d = draw_augmentation(
            m.augment,
            env_ids.numel(),
            m.active_pairs,
            has_paired=m.num_segments > 1,
            generator=self._env.generator,
            part_names=m.part_names,
        )
        m.augment_stats.add(d)
        m.flip[env_ids], m.off[env_ids] = d.flip, d.off
        m.removed[env_ids], m.stand_still[env_ids] = d.removed, d.stand_still
        m.offset[env_ids] = d.segment * m.num_frames
        m.label_offset[env_ids] = d.label_segment * m.num_frames

    def _write_start_state(self, env_ids: torch.Tensor, start: torch.Tensor) -> None:
        """The reference state at ``start`` plus noise, into the env's reset state of ``env_ids``
        (``start_state``: one compiled pass on CPU)."""
        env, m, n = self._env, self.state, env_ids.numel()

        def noise(scale: float, *shape: int) -> torch.Tensor:
            return (torch.rand(shape, generator=env.generator, dtype=torch.float64, device=env.device) * 2 - 1) * scale

        pose = noise(1.0, n, 6) * self._pose_noise
        twist = noise(1.0, n, 6) * self._velocity_noise
        joints = noise(self._joint_noise, n, len(self._start_index.joint_q))
        removed = m.removed[env_ids]
        away = removed.double()[:, None] * self._removed_offset
        write = start_state.write_kernel if env.device.type == "cpu" else start_state.write_torch
        write(m, self._start_index, start, pose, twist, joints, away, env.reset_qpos, env.reset_qvel, env.reset_ctrl)
        if self._fixed_props.numel():  # only worlds whose props move (removed now, or back from it)
            moved = removed != self._props_away[env_ids]
            if bool(moved.any()):
                ids, away = env_ids[moved], away[moved]
                pos = self._fixed_pos[None].expand(ids.numel(), -1, -1) + away[:, None, :]
                env.sim.set_param(WorldParam.BODY_POS, pos, env_ids=ids, index=self._fixed_props)
                self._props_away[ids] = removed[moved]
