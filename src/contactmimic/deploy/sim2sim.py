"""Sim-to-sim deployment: an exported ONNX tracking policy run in plain MuJoCo the way a real G1 runs it.

- The policy runs at its control period (50 Hz), through ONNX Runtime.
- The runner closes the joint PD loop itself at 1 kHz from the ONNX metadata (gains, default pose,
  action scale and clip, target ranges, effort limits): torques tau = kp (q* - q) - kd qd, clipped,
  applied as joint forces; the model's own servos are switched off. (Training simulates the servos
  as MuJoCo position actuators at 200 Hz with an implicit integrator: the difference is the sim-to-sim gap.)
- Observations are rebuilt from raw sensors only: joint encoders (``jointpos``/``jointvel``), the
  torso's orientation (``framequat`` of ``torso_link``) and the pelvis IMU (its orientation and
  angular velocity), plus what the robot's own software holds: the reference motion at its clock,
  the last action and the contact command.
- ``set_contact(body, on)`` switches a body's contact command mid-episode (None: follow the clip).

Only policies trained without state estimation deploy (``state_estimation=False`` in the task: the
actor has ``anchor_ori_error`` but neither ``anchor_pos_error``, whose anchor position needs the
robot's world position, nor ``base_lin_vel``); the runner says so otherwise.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from contactmimic import quat
from contactmimic.errors import ConfigError, check, reading
from contactmimic.motion.clip import MotionClip
from contactmimic.sim import names as sensor_names

PD_DT = 0.001
SUPPORTED_TERMS = (
    "reference",
    "anchor_ori_error",
    "base_ang_vel",
    "projected_gravity",
    "joint_pos",
    "joint_vel",
    "last_action",
    "contact_command",
)
ESTIMATED_TERMS = ("anchor_pos_error", "base_lin_vel")
"""Terms a real G1 cannot measure without a state estimator."""
ANCHOR = "torso_link"
IMU = "pelvis"
"""The body whose IMU gives the angular velocity and the gravity direction."""


def read_metadata(onnx_path: str | Path) -> dict:
    import onnx

    path = Path(onnx_path)
    if not path.is_file():
        raise ConfigError(f"no policy file {path} (or it is not a file).")
    with reading(path, "ONNX policy exported by `contactmimic export`"):
        meta = {p.key: json.loads(p.value) for p in onnx.load(str(path), load_external_data=False).metadata_props}
    missing = [k for k in ("state_layout", "state_scales", "joint_names", "control_dt") if k not in meta]
    if missing:
        raise ConfigError(f"{path} lacks the metadata {missing}; export the policy with `contactmimic export`.")
    return meta


class Sim2Sim:
    """The deployment loop of one robot in ``model`` (the training scene of ``clip``)."""

    def __init__(self, metadata: dict, clip: MotionClip, *, policy=None, model: mujoco.MjModel | None = None) -> None:
        from contactmimic.tasks.humanoid.config import build_tracking_scene

        terms = [name for name, _ in metadata["state_layout"]["actor"]]
        estimated = [t for t in terms if t in ESTIMATED_TERMS]
        if estimated:
            raise ConfigError(
                f"this policy observes {estimated}, which a real G1 cannot measure without a state "
                "estimator; train with state_estimation=False to deploy it."
            )
        unknown = [t for t in terms if t not in SUPPORTED_TERMS]
        if unknown:
            raise ConfigError(
                f"the deployment runner cannot rebuild the observation terms {unknown}; it supports "
                f"{list(SUPPORTED_TERMS)}."
            )
        check(metadata.get("history_group") is None, "the deployment runner supports policies without history.")
        self.meta, self.clip, self.policy = metadata, clip, policy
        self.terms = list(zip(terms, metadata["state_scales"]["actor"], strict=True))
        self.model = model if model is not None else build_tracking_scene(clip).model
        self.model.opt.timestep = PD_DT
        self.decimation = round(metadata["control_dt"] / PD_DT)
        check(
            abs(self.decimation * PD_DT - metadata["control_dt"]) < 1e-9,
            f"the control period {metadata['control_dt']} is not a multiple of {PD_DT} s.",
        )
        joints = metadata["joint_names"]
        self._jid = [self.model.joint(j).id for j in joints]
        self._qadr = np.array([self.model.jnt_qposadr[j] for j in self._jid])
        self._dadr = np.array([self.model.jnt_dofadr[j] for j in self._jid])
        # the model's servos off: the runner computes the PD torques
        for name in joints:
            act = self.model.actuator(name).id
            self.model.actuator_gainprm[act, :] = 0.0
            self.model.actuator_biasprm[act, :] = 0.0
        self.data = mujoco.MjData(self.model)
        self._sensor = {
            name: (self.model.sensor(name).adr[0], self.model.sensor(name).dim[0])
            for name in [
                *map(sensor_names.jointpos, joints),
                *map(sensor_names.jointvel, joints),
                sensor_names.framequat(ANCHOR),
                sensor_names.framequat(IMU),
                sensor_names.frameangvel(IMU),
            ]
        }
        self.kp, self.kd = np.array(metadata["kp"]), np.array(metadata["kd"])
        self.effort = np.array(metadata["effort_limit"])
        self.default = np.array(metadata["default_joint_pos"])
        self.ctrl_low, self.ctrl_high = np.array(metadata["ctrl_range"]).T
        self.action_scale, self.action_clip = np.asarray(metadata["action_scale"]), metadata["action_clip"]
        self.action_mode = metadata.get("action_mode", "offset")
        self.action_saturate = bool(metadata.get("action_saturate", False))
        check(
            self.action_mode in ("offset", "reference"),
            f"the runner deploys 'offset' or 'reference' actions; this policy's are {self.action_mode!r}.",
        )
        cols = clip.joint_index(joints)
        self._ref_q, self._ref_qd = clip.joint_pos[:, cols], clip.joint_vel[:, cols]
        anchor = clip.body_names.index(ANCHOR)
        self._ref_anchor = quat.to_matrix(clip.body_quat_w[:, anchor])
        self.time = 0
        self.last_action = np.zeros(len(joints))
        self.targets = self.default.copy()
        self.overrides: dict[str, bool | None] = {}
        self.latency_steps = 0
        """PD steps (1 ms each) before a new action's targets reach the joints: the robot's control latency."""

    @classmethod
    def from_onnx(cls, onnx_path: str | Path, clip: MotionClip) -> Sim2Sim:
        import onnxruntime as ort

        meta = read_metadata(onnx_path)
        with reading(onnx_path, "ONNX policy"):
            session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
        return cls(meta, clip, policy=session)

    # -- the robot's state, as its sensors give it ----------------------------------------------------

    def _read(self, name: str) -> np.ndarray:
        adr, dim = self._sensor[name]
        return self.data.sensordata[adr : adr + dim]

    def joint_pos(self) -> np.ndarray:
        return np.array([self._read(sensor_names.jointpos(j))[0] for j in self.meta["joint_names"]])

    def joint_vel(self) -> np.ndarray:
        return np.array([self._read(sensor_names.jointvel(j))[0] for j in self.meta["joint_names"]])

    # -- the contact command --------------------------------------------------------------------------

    def set_contact(self, body: str, on: bool | None) -> None:
        """Command ``body`` into contact (True: on every part the clip ever puts it on), out of it
        (False), or back to the clip's labels (None)."""
        if body not in self.clip.contact_body_names:
            raise ConfigError(f"set_contact: unknown body {body!r}; bodies: {list(self.clip.contact_body_names)}.")
        self.overrides[body] = on

    def command(self) -> np.ndarray:
        """(B, P) bool the contact command now."""
        labels = self.clip.contact_labels[min(self.time, self.clip.num_frames - 1)].copy()
        for body, on in self.overrides.items():
            b = self.clip.contact_body_names.index(body)
            if on is None:
                continue
            labels[b] = self.clip.contact_labels[:, b].any(axis=0) if on else False
        return labels

    # -- the observation, term by term as in training -------------------------------------------------

    def observation(self) -> np.ndarray:
        t = min(self.time, self.clip.num_frames - 1)
        parts = []
        for name, scale in self.terms:
            if name == "reference":
                value = np.concatenate([self._ref_q[t], self._ref_qd[t] * 0.1])
            elif name == "anchor_ori_error":
                rot = quat.to_matrix(self._read(sensor_names.framequat(ANCHOR)).copy())
                ref = self._ref_anchor[t]
                value = np.concatenate([rot.T @ ref[:, 0], rot.T @ ref[:, 1]])
            elif name == "base_ang_vel":  # the gyro: the pelvis's angular velocity in its own frame
                rot = quat.to_matrix(self._read(sensor_names.framequat(IMU)).copy())
                value = rot.T @ self._read(sensor_names.frameangvel(IMU))
            elif name == "projected_gravity":
                rot = quat.to_matrix(self._read(sensor_names.framequat(IMU)).copy())
                value = rot.T @ np.array([0.0, 0.0, -1.0])
            elif name == "joint_pos":
                value = self.joint_pos() - self.default
            elif name == "joint_vel":
                value = self.joint_vel()
            elif name == "last_action":
                value = self.last_action
            else:  # contact_command (no noise at deployment)
                value = self.command().astype(float).reshape(-1)
            parts.append(value * scale)
        return np.concatenate(parts).astype(np.float32)

    # -- running ----------------------------------------------------------------------------------------

    def reset(self, frame: int = 0) -> None:
        """Put the robot (and props) in the clip's state at ``frame``."""
        from contactmimic.motion.scene import clip_props, clip_qpos

        mujoco.mj_resetData(self.model, self.data)
        qpos = clip_qpos(self.model, self.clip, clip_props(self.clip))
        self.data.qpos[:] = qpos[frame]
        self.data.qvel[self._dadr] = self._ref_qd[frame]
        mujoco.mj_forward(self.model, self.data)
        self.time, self.last_action = frame, np.zeros_like(self.last_action)
        self.targets = self.data.qpos[self._qadr].copy()

    def action_base(self) -> np.ndarray:
        """(A,) what an action is added to: the default pose (``offset``) or, for a policy trained
        with ``action_mode='reference'``, the reference's joint positions at the runner's clock."""
        return self._ref_q[min(self.time, len(self._ref_q) - 1)] if self.action_mode == "reference" else self.default

    def act(self, action: np.ndarray) -> None:
        """One control period: new PD targets from ``action``, then ``decimation`` 1 kHz PD steps; the
        first ``latency_steps`` of them still track the previous period's targets."""
        action = np.asarray(action, dtype=float)
        clipped = np.clip(action, -self.action_clip, self.action_clip) if self.action_clip else action
        previous, base = self.targets, self.action_base()
        self.targets = np.clip(base + self.action_scale * clipped, self.ctrl_low, self.ctrl_high)
        for k in range(self.decimation):
            target = previous if k < self.latency_steps else self.targets
            q, qd = self.data.qpos[self._qadr], self.data.qvel[self._dadr]
            tau = np.clip(self.kp * (target - q) - self.kd * qd, -self.effort, self.effort)
            self.data.qfrc_applied[:] = 0.0
            self.data.qfrc_applied[self._dadr] = tau
            mujoco.mj_step(self.model, self.data)
        # the action the env kept in training (``envs.env.ContactEnv.step``): clipped, and saturated
        self.last_action = (self.targets - base) / self.action_scale if self.action_saturate else clipped
        self.time += 1

    def step(self) -> np.ndarray:
        """Observe, run the policy, act; returns the action."""
        check(self.policy is not None, "Sim2Sim.step needs a policy (from_onnx).")
        obs = self.observation()[None]
        action = self.policy.run(None, {self.policy.get_inputs()[0].name: obs})[0][0]
        self.act(action)
        return action

    def run(self, steps: int, *, switches: dict[int, dict[str, bool | None]] | None = None) -> dict:
        """``steps`` control steps from the clip's first frame; ``switches[step] = {body: on}`` changes
        the contact command at that step. Returns the pelvis height and the measured contacts per step."""
        from contactmimic.contact.sensor import ContactSensor
        from contactmimic.tasks.humanoid.config import build_tracking_scene

        contact = ContactSensor(self.model, build_tracking_scene(self.clip).contact)
        self.reset(0)
        heights, made, commanded = [], [], []
        pelvis = self.model.body("pelvis").id
        for k in range(steps):
            for body, on in (switches or {}).get(k, {}).items():
                self.set_contact(body, on)
            commanded.append(self.command())
            self.step()
            heights.append(float(self.data.xpos[pelvis, 2]))
            import torch

            made.append(contact.read(torch.from_numpy(self.data.sensordata.copy()).unsqueeze(0)).labels[0].numpy())
        return {"pelvis_height": np.array(heights), "measured": np.array(made), "commanded": np.array(commanded)}


def render_on_off(
    onnx_path: str | Path,
    clip: MotionClip,
    out: str | Path,
    *,
    steps: int | None = None,
    width: int = 480,
    height: int = 360,
    fps: int = 25,
) -> int:
    """An mp4 of the policy with the clip's contact command (left) and with every contact command
    off (right), side by side, same start; returns the number of frames."""
    from contactmimic.video import make_renderer, write_mp4

    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"deploy: the video must be an .mp4 file, got {out}.")
    steps = steps or clip.num_frames - 1
    runners = [Sim2Sim.from_onnx(onnx_path, clip) for _ in range(2)]
    for body in clip.contact_body_names:
        runners[1].set_contact(body, False)
    renderers = [make_renderer(r.model, width, height) for r in runners]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = 2.6, 135.0, -15.0
    every = max(1, round(1.0 / (fps * runners[0].meta["control_dt"])))
    for r in runners:
        r.reset(0)
    frames = []
    for k in range(steps):
        for r in runners:
            r.step()
        if k % every == 0:
            images = []
            for r, renderer in zip(runners, renderers, strict=True):
                camera.lookat[:] = r.data.body("pelvis").xpos * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, 0.6])
                renderer.update_scene(r.data, camera)
                images.append(renderer.render().copy())
            frames.append(np.concatenate(images, axis=1))
    for renderer in renderers:
        renderer.close()
    write_mp4(frames, out, fps)
    return len(frames)
