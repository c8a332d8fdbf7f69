"""The viewer's simulation, with no GUI in it: one world of a task's env driven by a policy, paced
to wall time, with the controls a person needs as plain methods (the web and native viewers only
call these; the tests call them too).

- ``HumanoidSession``: the G1 on its clip. Contact ON / OFF / follow-the-clip per commanded body
  (``set_contact``), a frame to start episodes from (``start_here``), the reference's tracked
  bodies for the ghost, and per step the commanded against the measured contact and force.
- ``HandSession``: the hand on one object. The object from the list (``set_object``), the part's
  damping (``set_damping``, x1-x8 of nominal, kept across resets), resets with the task's grasp
  noise, and per step the handle force and the opening.

Both: ``pause``/``step_once``/``reset``, ``speed``, and ``advance(wall_dt)`` that runs as many
control steps as ``wall_dt`` seconds at ``speed`` x real time buy (at most ``MAX_STEPS_PER_TICK``).
"""

from __future__ import annotations

import collections
from typing import Any

import mujoco
import numpy as np
import torch

from contactmimic.errors import ConfigError, check, unknown_name
from contactmimic.viewer.policy import PlayPolicy

CONTACT_MODES = {"on": 1, "off": 0, "clip": -1}
"""A body's contact command in the viewer: on, off, or follow the clip's labels."""
DAMPING_RANGE = (1.0, 8.0)
"""The hand viewer's damping slider: x1 to x8 of the part's nominal damping."""
MAX_STEPS_PER_TICK = 10
PLOT_LENGTH = 250
"""Control steps kept for the live plots (5 s at 50 Hz)."""


class PlaySession:
    """One world of ``env`` driven by ``act``; ``plot`` holds the last ``PLOT_LENGTH`` steps' values."""

    TYPICAL_FORCE = 500.0
    """Newtons drawn as a 0.3 m contact-force arrow (MuJoCo scales arrows by ``vis.map.force / meanmass``;
    its default makes the hand's kilonewton pulls metres long)."""

    def __init__(self, env: Any, act) -> None:
        self.env, self.act = env, act
        env.model.vis.map.force = 0.3 * float(env.model.stat.meanmass) / self.TYPICAL_FORCE  # drawing only
        self.paused = False
        self.speed = 1.0
        self.steps = 0
        """Control steps taken since the session started."""
        self.episodes = 0
        self._budget = 0.0
        self.data = mujoco.MjData(env.model)
        """World 0's state for rendering (``render_data`` fills it)."""
        self.plot: collections.deque[dict[str, float]] = collections.deque(maxlen=PLOT_LENGTH)
        with torch.inference_mode():
            self._obs = env.reset()
        self._after_reset()

    def step_once(self) -> bool:
        """One control step of the policy; True when the episode ended (the world has reset)."""
        with torch.inference_mode():
            actions = self.act(self._obs)
            self._obs, _, dones, _ = self.env.step(actions)
        self.steps += 1
        done = bool(dones[0])
        if done:
            self.episodes += 1
            self._after_reset()
        else:
            self.plot.append({"t": self.steps * self.env.step_dt, **self.measure()})
        return done

    def advance(self, wall_dt: float) -> int:
        """Run the control steps ``wall_dt`` wall seconds buy at ``speed`` (none while paused)."""
        if self.paused:
            self._budget = 0.0
            return 0
        self._budget = min(self._budget + wall_dt * self.speed, MAX_STEPS_PER_TICK * self.env.step_dt)
        n = int(self._budget // self.env.step_dt)
        self._budget -= n * self.env.step_dt
        for _ in range(n):
            self.step_once()
        return n

    def reset(self) -> None:
        with torch.inference_mode():
            self._obs = self.env.reset()
        self._after_reset()

    def render_data(self) -> mujoco.MjData:
        """World 0's state in an ``MjData`` (kinematics and contacts computed) for a viewer."""
        self.data.qpos[:] = self.env.sim.qpos[0].numpy()
        self.data.qvel[:] = self.env.sim.qvel[0].numpy()
        mujoco.mj_forward(self.env.model, self.data)
        return self.data

    def plot_series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of one plotted quantity over the kept steps."""
        rows = list(self.plot)
        return np.array([r["t"] for r in rows]), np.array([r.get(key, np.nan) for r in rows])

    def measure(self) -> dict[str, float]:
        return {}

    def _after_reset(self) -> None:
        self.plot.clear()

    def close(self) -> None:
        self.env.close()


class HumanoidSession(PlaySession):
    """The G1 tracking its clip, every episode from ``start_frame`` (0: the clip's first frame)."""

    def __init__(self, policy: PlayPolicy, *, num_threads: int = 1) -> None:
        from contactmimic.envs.env import ContactEnv
        from contactmimic.motion.augment import AugmentCfg
        from contactmimic.registry import make_env_cfg
        from contactmimic.tasks.humanoid.commands import motion_command

        cfg = make_env_cfg(
            policy.task,
            num_envs=1,
            num_threads=num_threads,
            **policy.task_overrides,
            randomize=False,
            observation_noise=False,
            command_noise=0.0,
            augment=AugmentCfg(condition="original-on"),
        )
        env = ContactEnv(cfg)
        self.command = motion_command(env)
        self.bodies = list(env.contact_sensor.spec.bodies) if env.contact_sensor is not None else []
        self.commanded_bodies = [b for i, b in enumerate(self.bodies) if bool(self.command.state.active_pairs[i].any())]
        """The bodies the clip ever puts in contact (the ones an ON command can act on)."""
        self.modes = dict.fromkeys(self.bodies, "clip")
        self.num_frames = self.command.state.num_frames
        super().__init__(env, policy.actor(env))

    @property
    def frame(self) -> int:
        return int(self.command.state.local_time[0])

    def set_contact(self, body: str, mode: str) -> None:
        """``mode`` 'on', 'off' or 'clip' for contact body ``body``, from this step on."""
        if body not in self.bodies:
            raise unknown_name("contact body", body, self.bodies)
        if mode not in CONTACT_MODES:
            raise unknown_name("contact mode", mode, CONTACT_MODES)
        self.command.set_contact_override(self.bodies.index(body), CONTACT_MODES[mode])
        self.modes[body] = mode
        self._refresh_observation()

    def commanded(self) -> np.ndarray:
        """(B,) bool whether each body is commanded into contact now (on any part)."""
        return self.env.commands["contact"][0].any(dim=-1).numpy()

    def start_here(self, frame: int) -> None:
        """Start a new episode at ``frame`` of the clip, and every later one there too."""
        check(0 <= frame < self.num_frames, f"frame must be in [0, {self.num_frames}), got {frame}.")
        self.command.start_frame = int(frame)
        self.reset()

    def reference_body_pos(self) -> np.ndarray:
        """(14, 3) the reference's tracked bodies now (world frame): the ghost."""
        m = self.command.state
        return m.body_pos[m.time[0]].numpy()

    def measure(self) -> dict[str, float]:
        contact = self.env.contact
        out = {}
        for i, body in enumerate(self.bodies):
            out[f"{body}.commanded"] = float(self.env.commands["contact"][0, i].any())
            out[f"{body}.measured"] = float(contact.labels[0, i].any())
            out[f"{body}.force"] = float(contact.forces[0, i].sum())
        return out

    def _after_reset(self) -> None:
        super()._after_reset()
        self._refresh_observation()

    def _refresh_observation(self) -> None:
        """The observation again after a command change, so the policy's next action sees it."""
        with torch.inference_mode():
            self._obs = self.env.refresh_observations()


class HandSession(PlaySession):
    """The hand on ``object_name`` with the part's damping at ``damping`` x nominal."""

    TYPICAL_FORCE = 1500.0

    def __init__(self, policy: PlayPolicy, object_name: str, *, damping: float = 1.0, num_threads: int = 1) -> None:
        self.policy, self.num_threads = policy, num_threads
        self.damping = damping
        self._build(object_name)

    def _build(self, object_name: str) -> None:
        """The opening task of ``object_name`` in one world, damping fixed (the session sets it), the
        task's grasp noise at every reset, and episodes that run to their time-out rather than end
        at success as training's do, so a person sees what the policy does once the part is open."""
        from contactmimic.assets.articulated.library import resolve_object
        from contactmimic.envs.env import ContactEnv
        from contactmimic.envs.mixed import with_sim
        from contactmimic.sim import names as sensor_names
        from contactmimic.tasks.articulated import DEFAULT_OBJECTS, articulated_env_cfg, with_fixed_damping
        from contactmimic.tasks.articulated.scene import OBJECT_PREFIX

        if object_name not in DEFAULT_OBJECTS:
            raise unknown_name("object", object_name, DEFAULT_OBJECTS)
        check(
            DAMPING_RANGE[0] <= self.damping <= DAMPING_RANGE[1],
            f"damping must be in [{DAMPING_RANGE[0]:g}, {DAMPING_RANGE[1]:g}] x nominal, got {self.damping}.",
        )
        self.object_name = object_name
        info = resolve_object(object_name)[2]
        overrides = {k: v for k, v in self.policy.task_overrides.items() if k != "object"}
        cfg = articulated_env_cfg(object=object_name, terminate_on_success=False, **overrides)
        env = ContactEnv(with_fixed_damping(with_sim(cfg, num_envs=1, num_threads=self.num_threads), 1.0))
        joint = env.model.joint(OBJECT_PREFIX + info.joint)
        self._dof = torch.tensor([int(env.model.jnt_dofadr[joint.id])])
        self._nominal = float(env.model.dof_damping[self._dof[0]])
        self._joint_col = env.sensors.columns([sensor_names.jointpos(OBJECT_PREFIX + info.joint)])[0]
        self._handle = env.contact_sensor.spec.part_index("handle")
        self._demo_opening = float(info.demo_opening)
        if hasattr(self, "env"):
            self.env.close()
        super().__init__(env, self.policy.actor(env))

    def set_object(self, object_name: str) -> None:
        """Switch to another object (a new env of its task; the policy stays)."""
        self._build(object_name)

    def set_damping(self, scale: float) -> None:
        """The part's damping at ``scale`` x nominal from now on (and after every reset)."""
        if not DAMPING_RANGE[0] <= scale <= DAMPING_RANGE[1]:
            raise ConfigError(
                f"damping must be in [{DAMPING_RANGE[0]:g}, {DAMPING_RANGE[1]:g}] x nominal, got {scale}."
            )
        self.damping = float(scale)
        self._apply_damping()

    def part_damping(self) -> float:
        """The part joint's damping in the simulated world now (N s/m or N m s/rad)."""
        from contactmimic.sim.backend import WorldParam

        return float(self.env.sim.get_param(WorldParam.JOINT_DAMPING)[0, self._dof[0]])

    def measure(self) -> dict[str, float]:
        return {
            "opening": float(self.env.sensordata[0, self._joint_col]) / self._demo_opening,
            "handle_force": float(self.env.contact.forces[0, :, self._handle].sum()),
        }

    def _apply_damping(self) -> None:
        from contactmimic.sim.backend import WorldParam

        values = torch.full((1, 1), self._nominal * self.damping, dtype=torch.float64)
        self.env.sim.set_param(WorldParam.JOINT_DAMPING, values, env_ids=torch.tensor([0]), index=self._dof)

    def _after_reset(self) -> None:
        super()._after_reset()
        self._apply_damping()


def make_session(
    policy: PlayPolicy, *, object_name: str | None = None, damping: float = 1.0, num_threads: int = 1
) -> PlaySession:
    """The session of ``policy``'s system: the humanoid on its clip, or the hand on ``object_name``
    (default: the object the policy was trained on)."""
    if policy.is_humanoid:
        if object_name is not None:
            raise ConfigError(f"--object is for hand policies; {policy.path} is a humanoid policy ({policy.task}).")
        return HumanoidSession(policy, num_threads=num_threads)
    if object_name is None:
        object_name = policy.task.removeprefix("open-")
    return HandSession(policy, object_name, damping=damping, num_threads=num_threads)
