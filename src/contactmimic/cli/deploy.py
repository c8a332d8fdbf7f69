"""CLI commands that run an exported tracking policy as the robot runs it: deploy (one episode in
plain MuJoCo, optionally switching the contact command) and sim2sim (the randomized trials of
``eval.sim2sim``). Both take an ONNX file or a shipped policy's name, and the motion as a clip
file, a library motion, or (by default) the motion the policy was trained on."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from contactmimic.errors import ConfigError


def policy_and_clip(command: str, policy: str, clip: str | None, motion: str | None):
    """(ONNX path, MotionClip) of a deploy command's arguments, with one clear error for each bad
    combination: a checkpoint (export it first), both or an unknown motion, a policy of no motion."""
    from contactmimic.deploy.sim2sim import read_metadata
    from contactmimic.motion.clip import MotionClip
    from contactmimic.policies import resolve_policy

    path = resolve_policy(policy)
    if path.suffix != ".onnx":
        raise ConfigError(
            f"{command}: runs an exported policy; export {path} with `contactmimic export "
            f"{path} --onnx` or give a shipped policy's name (`contactmimic policies`)."
        )
    if clip is not None and motion is not None:
        raise ConfigError(f"{command}: give the motion as --clip FILE.npz or --motion NAME, not both.")
    if clip is not None:
        return path, MotionClip.load(clip)
    from contactmimic.motion.library import library_clip, motion_spec

    if motion is None:
        task = read_metadata(path).get("task", "")
        if not task.startswith("motion-"):
            raise ConfigError(
                f"{command}: {path} was trained on {task!r}, not a library motion; give --clip "
                "FILE.npz or --motion NAME."
            )
        motion = task.removeprefix("motion-").removesuffix("-keypoint")
    motion_spec(motion)  # a clear error for an unknown name
    return path, library_clip(motion)


@dataclass(frozen=True)
class Deploy:
    """Run an exported ONNX tracking policy in plain MuJoCo as the robot runs it (own 1 kHz PD, IMU and
    encoder observations), optionally switching contact commands mid-episode; prints a JSON summary."""

    policy: tyro.conf.Positional[str]
    """The exported policy (.onnx, from `contactmimic export`, trained with state_estimation=False) or
    a shipped policy's name (`contactmimic policies`)."""
    clip: str | None = None
    """A clip file; or --motion; default: the motion the policy was trained on."""
    motion: str | None = None
    """A library motion (authored on the fly)."""
    steps: int | None = None
    """Control steps (default: the clip's length)."""
    switch: tuple[str, ...] = ()
    """STEP:BODY=on|off|clip, e.g. 100:pelvis=off."""
    video: str | None = None
    """Also write an mp4 of the command as in the clip (left) against every command off (right)."""


def run_deploy(cmd: Deploy, ctx) -> int:
    from contactmimic.deploy.sim2sim import Sim2Sim, render_on_off

    policy, clip = policy_and_clip("deploy", cmd.policy, cmd.clip, cmd.motion)
    switches: dict[int, dict] = {}
    for item in cmd.switch:
        step, _, rest = item.partition(":")
        body, _, state = rest.partition("=")
        if not step.isdigit() or state not in ("on", "off", "clip"):
            raise ConfigError(f"deploy: --switch takes STEP:BODY=on|off|clip, got {item!r}.")
        switches.setdefault(int(step), {})[body] = {"on": True, "off": False, "clip": None}[state]
    out = Sim2Sim.from_onnx(policy, clip).run(cmd.steps or clip.num_frames - 1, switches=switches)
    summary = {
        "steps": len(out["pelvis_height"]),
        "final_pelvis_height": float(out["pelvis_height"][-1]),
        "min_pelvis_height": float(out["pelvis_height"].min()),
        "steps_in_contact": float(out["measured"].reshape(len(out["measured"]), -1).any(axis=1).mean()),
    }
    if cmd.video:
        summary["video_frames"] = render_on_off(policy, clip, cmd.video, steps=cmd.steps)
        summary["video"] = cmd.video
    print(json.dumps(summary))
    return 0


@dataclass(frozen=True)
class Sim2SimTrials:
    """Randomized sim-to-sim trials of a deployable policy (``eval.sim2sim``): RUNS per command setting
    (on: the clip's labels; off: every command off), each with training's mass and friction ranges,
    joint start noise and a control latency; success = the clip completed without a fall and the
    commanded contact made (on) or avoided (off). Prints the summary as JSON; --out writes every trial."""

    policy: tyro.conf.Positional[str]
    """The exported policy (.onnx) or a shipped policy's name."""
    clip: str | None = None
    """A clip file; or --motion; default: the motion the policy was trained on."""
    motion: str | None = None
    """A library motion."""
    runs: int = 10
    """Trials per command setting."""
    latency_ms: int = 1
    """Control latency in 1 ms PD steps."""
    joint_noise: float = 0.1
    """Start-state noise on every joint, U(-x, x) rad."""
    nominal: bool = False
    """No mass or friction randomization."""
    seed: int = 0
    out: str | None = None
    """Write the summary and every trial's record here (JSON)."""


def run_sim2sim(cmd: Sim2SimTrials, ctx) -> int:
    from contactmimic.eval.sim2sim import TrialCfg, run_trials, save_trials

    cfg = TrialCfg(
        runs=cmd.runs, latency_ms=cmd.latency_ms, joint_noise=cmd.joint_noise, randomize=not cmd.nominal, seed=cmd.seed
    )
    policy, clip = policy_and_clip("sim2sim", cmd.policy, cmd.clip, cmd.motion)
    result = run_trials(policy, clip, cfg) | {"command": "contactmimic " + " ".join(ctx.argv)}
    if cmd.out:
        save_trials(result, Path(cmd.out))
    print(json.dumps({"policy": cmd.policy, "cfg": result["cfg"], "summary": result["summary"]}))
    return 0
