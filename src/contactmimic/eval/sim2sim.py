"""Sim-to-sim trials: a deployed policy run many times through ``Sim2Sim`` against what a real robot
meets, and scored the way a hardware run is (the issue's protocol for the study's five real-world
motions: success = the clip completed without a fall and the commanded contact made or avoided).

Each trial draws, from its own seed:
- the model's randomization, training's ranges (``tasks.humanoid.config.randomization_events``):
  link masses x U(0.9, 1.1), joint friction U(0, 0.3) N m, floor friction x U(0.3, 1.6), the props'
  friction x U(0.5, 1.5) and a free prop's mass x U(0.7, 1.3); no pushes;
- the start state: the clip's first frame with every robot joint offset by U(-0.1, 0.1) rad (the
  joint noise of training's start; the root is not kicked, as in mjlab's play mode);
- a control latency of ``latency_ms`` PD steps (``Sim2Sim.latency_steps``, 1 ms each).

Two command settings: ``on`` (the clip's own contact labels, as the study's command "as in the
clip") and ``off`` (every body's command off). A trial **falls** when the torso's height is more
than 0.25 m from the reference's or its tilt error (the z component of gravity in the torso frame,
robot against reference) is above 0.8 (training's ``AnchorTermination``), read from the simulator as
a motion-capture room would. The contact is **made** when the motion's pairs (those the clip ever
puts in contact) are in contact in at least half the share of steps the clip labels them in contact,
**avoided** when they are in contact in at most 0.02 of the steps. Neither asks how well the body
tracks (a policy that stands still against the board makes the wipe's contact), so each trial also
records its MPJPE (root-relative and global, the evaluation's 14 bodies), reported beside the success.

Written here rather than through the training env because a trial must run the deployment loop
itself (1 kHz PD, encoder and IMU observations), which the training env does not simulate.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np

from contactmimic import quat
from contactmimic.errors import ConfigError, check
from contactmimic.motion.clip import MotionClip

SETTINGS = ("on", "off")
FALL_HEIGHT = 0.25
FALL_GRAVITY = 0.8
MADE_SHARE = 0.5
"""Contact made: the motion's pairs in contact in at least this share of the clip's own share of steps."""
AVOIDED_SHARE = 0.02
"""Contact avoided: the motion's pairs in contact in at most this share of steps."""


@dataclass(frozen=True)
class TrialCfg:
    runs: int = 10
    """Trials per command setting."""
    latency_ms: int = 1
    """Control latency, in PD steps of 1 ms (the issue: one PD step or more)."""
    joint_noise: float = 0.1
    """Start-state noise on every robot joint, U(-x, x) rad."""
    randomize: bool = True
    """Masses and frictions drawn per trial (training's ranges); False: the nominal model."""
    seed: int = 0

    def __post_init__(self) -> None:
        check(self.runs >= 1, f"runs must be at least 1, got {self.runs}.")
        check(self.latency_ms >= 0, f"latency_ms must be 0 or more PD steps, got {self.latency_ms}.")
        check(self.joint_noise >= 0, f"joint_noise must be 0 or more rad, got {self.joint_noise}.")


def randomize_model(model: mujoco.MjModel, clip: MotionClip, rng: np.random.Generator) -> dict:
    """Draws training's randomization into ``model`` in place; returns what was drawn (for the record)."""
    from contactmimic.assets.g1.robot import body_names, joint_order
    from contactmimic.assets.props import part_geoms
    from contactmimic.motion.scene import clip_props

    bodies = [model.body(n).id for n in body_names()]
    model.body_mass[bodies] *= rng.uniform(0.9, 1.1, len(bodies))
    dofs = [model.jnt_dofadr[model.joint(j).id] for j in joint_order()]
    model.dof_frictionloss[dofs] = rng.uniform(0.0, 0.3, len(dofs))
    floor = model.geom("floor").id
    floor_scale = float(rng.uniform(0.3, 1.6))
    model.geom_friction[floor] *= floor_scale
    drawn = {"floor_friction_scale": round(floor_scale, 3)}
    props = clip_props(clip)
    for prop in props:
        scale = float(rng.uniform(0.5, 1.5))
        for geoms in part_geoms(prop).values():
            for g in geoms:
                model.geom_friction[model.geom(g).id] *= scale
        drawn[f"{prop.body_name}_friction_scale"] = round(scale, 3)
        if prop.free:
            mass = float(rng.uniform(0.7, 1.3))
            model.body_mass[model.body(prop.body_name).id] *= mass
            drawn[f"{prop.body_name}_mass_scale"] = round(mass, 3)
    return drawn


def load_policy(onnx_path: str | Path) -> tuple[dict, object]:
    """(metadata, ONNX Runtime session) of a deployable policy, read once for all its trials."""
    import onnxruntime as ort

    from contactmimic.deploy.sim2sim import read_metadata

    meta = read_metadata(onnx_path)
    return meta, ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])


def run_trial(
    onnx_path: str | Path,
    clip: MotionClip,
    setting: str,
    cfg: TrialCfg,
    index: int,
    loaded: tuple[dict, object] | None = None,
) -> dict:
    """One trial (``index`` picks its seed); returns its record. ``loaded``: ``load_policy``'s result,
    so many trials read the file once."""
    from contactmimic.contact.sensor import ContactSensor
    from contactmimic.deploy.sim2sim import ANCHOR, Sim2Sim
    from contactmimic.tasks.humanoid.config import build_tracking_scene

    check(setting in SETTINGS, f"setting must be one of {list(SETTINGS)}, got {setting!r}.")
    rng = np.random.default_rng([cfg.seed, SETTINGS.index(setting), index])
    scene = build_tracking_scene(clip)
    drawn = randomize_model(scene.model, clip, rng) if cfg.randomize else {}
    meta, session = loaded if loaded is not None else load_policy(onnx_path)
    runner = Sim2Sim(meta, clip, policy=session, model=scene.model)
    runner.latency_steps = cfg.latency_ms
    if setting == "off":
        for body in clip.contact_body_names:
            runner.set_contact(body, False)
    runner.reset(0)
    qadr = runner._qadr
    runner.data.qpos[qadr] += rng.uniform(-cfg.joint_noise, cfg.joint_noise, len(qadr))
    mujoco.mj_forward(runner.model, runner.data)
    runner.targets = runner.data.qpos[qadr].copy()
    contact = ContactSensor(runner.model, scene.contact)
    torso = runner.model.body(ANCHOR).id
    anchor = clip.body_names.index(ANCHOR)
    steps = clip.num_frames - 1
    motion = clip.contact_labels.reshape(clip.num_frames, -1).any(axis=0)  # (B * P,) the motion's pairs
    clip_share = float(clip.contact_labels.reshape(clip.num_frames, -1)[1:, motion].any(axis=1).mean())
    import torch

    from contactmimic.eval.humanoid import mpjpe
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

    tracked = [runner.model.body(b).id for b in TRACKED_BODIES]
    tracked_clip = [clip.body_names.index(b) for b in TRACKED_BODIES]
    touched, fell_at, body_pos, reference_pos = [], None, [], []
    for _ in range(steps):
        runner.step()
        t = min(runner.time, clip.num_frames - 1)
        body_pos.append(runner.data.xpos[tracked].copy())
        reference_pos.append(clip.body_pos_w[t, tracked_clip])
        labels = contact.read(torch.from_numpy(runner.data.sensordata.copy()).unsqueeze(0)).labels[0].numpy()
        touched.append(bool(labels.reshape(-1)[motion].any()))
        height_error = abs(float(runner.data.xpos[torso, 2] - clip.body_pos_w[t, anchor, 2]))
        g_robot = quat.to_matrix(runner.data.xquat[torso].copy()).T @ np.array([0.0, 0.0, -1.0])
        g_ref = quat.to_matrix(clip.body_quat_w[t, anchor].astype(float)).T @ np.array([0.0, 0.0, -1.0])
        if height_error > FALL_HEIGHT or abs(float(g_robot[2] - g_ref[2])) > FALL_GRAVITY:
            fell_at = runner.time
            break
    share = float(np.mean(touched)) if touched else 0.0
    glob, rel = mpjpe(np.array(body_pos), np.array(reference_pos), TRACKED_BODIES.index("pelvis"))
    contact_ok = share >= MADE_SHARE * clip_share if setting == "on" else share <= AVOIDED_SHARE
    return {
        "setting": setting,
        "trial": index,
        "fell": fell_at is not None,
        "fell_at_step": fell_at,
        "steps": len(touched),
        "motion_pair_share": round(share, 4),
        "clip_share": round(clip_share, 4),
        "mpjpe_root_mm": round(rel, 1),
        "mpjpe_global_mm": round(glob, 1),
        "contact_ok": bool(contact_ok),
        "success": bool(fell_at is None and contact_ok),
        "drawn": drawn,
    }


def run_trials(onnx_path: str | Path, clip: MotionClip, cfg: TrialCfg = TrialCfg()) -> dict:
    """``cfg.runs`` trials per command setting; per setting the success rate, falls and contact."""
    if not clip.contact_body_names:
        raise ConfigError("sim2sim trials need a clip with contact labels; this clip has none.")
    loaded = load_policy(onnx_path)
    trials = [run_trial(onnx_path, clip, s, cfg, i, loaded) for s in SETTINGS for i in range(cfg.runs)]
    summary = {}
    for s in SETTINGS:
        rows = [t for t in trials if t["setting"] == s]
        summary[s] = {
            "success": sum(t["success"] for t in rows) / len(rows),
            "fell": sum(t["fell"] for t in rows) / len(rows),
            "contact_ok": sum(t["contact_ok"] for t in rows) / len(rows),
            **{
                k: round(float(np.mean([t[k] for t in rows])), 4)
                for k in ("motion_pair_share", "mpjpe_root_mm", "mpjpe_global_mm")
            },
            "runs": len(rows),
        }
    return {"policy": str(onnx_path), "cfg": asdict(cfg), "summary": summary, "trials": trials}


def save_trials(result: dict, path: str | Path) -> Path:
    """Writes ``result`` as JSON, atomically."""
    from contactmimic.atomic import write_json

    return write_json(result, path)
