"""The contact-controllability protocol of CONTACTMimic: does changing only the contact command
change the behaviour while the keypoints stay fixed?

For each method (one trained checkpoint per seed) and each of the 4 conditions of
``motion.augment.CONDITIONS`` (keypoints of the original clip or of its inflated-geometry variant,
x contact command on = the original's contacts, or off), one episode per world from the clip's
first frame, without domain randomization or pushes, observations and command clean
(``CLEAN_OBSERVATIONS``). Per episode, the metrics of
``eval.humanoid``: contact precision, recall and F1 against the condition's command (undefined
when the command is off: nothing is commanded), how many of the motion's own contact pairs were
made (the original clip's labels, whatever the command: under "off" a controllable policy makes
few), the fraction of steps in contact, impulse, key-joint torque, MPJPE, object displacement,
terminations, jerk; per (method, condition, metric), the mean and a 95 % hierarchical bootstrap CI
over seeds and episodes. The keypoint-only baseline (``motion-NAME-keypoint``) never observes the
command, so its on/off rows differ only by chance; the command is still what its contacts are
scored against. Output: a versioned JSON and a markdown report with the study's layout (metrics x
command on/off, per keypoint source and method) and a plot of contact F1.
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from contactmimic.assets.props import prop_of_free_joint
from contactmimic.atomic import write_json
from contactmimic.errors import ConfigError, check
from contactmimic.eval import humanoid as metrics
from contactmimic.eval.stats import bootstrap_mean
from contactmimic.motion.augment import CONDITIONS, AugmentCfg, split_condition
from contactmimic.runs.policy_file import policy_actor
from contactmimic.sim import names as sensor_names
from contactmimic.tasks.humanoid.commands import motion_command

RESULTS_FORMAT = "contactmimic-contact-eval/1"
CLEAN_OBSERVATIONS = {"observation_noise": False, "command_noise": 0.0}
"""Evaluation observes clean values, as mjlab's play mode does: training's observation noise and the
+-0.1 noise on the observed contact command are corruptions for robustness, not part of the task.
(The command's noise left on at evaluation doubled CONTACTMimic's joint jerk on lean_against_table,
seed 0: 1398 against 603, and its terminations, 0.125 against 0.062.)"""
METRICS = (
    "contact_f1",
    "contact_precision",
    "contact_recall",
    "contact_bodies",
    "contact_steps",
    "contact_steps_motion",
    "contact_steps_other",
    "contact_impulse",
    "key_torque",
    "mpjpe_global_mm",
    "mpjpe_root_mm",
    "object_displacement",
    "object_lift",
    "terminated",
    "joint_jerk",
    "length",
)


@dataclass
class EpisodeLog:
    commanded: np.ndarray
    """(T, B, P) the command the world was given (the condition's)."""
    original: np.ndarray
    """(T, B, P) the original clip's labels at the world's frame (what "on" commands)."""
    measured: np.ndarray
    forces: np.ndarray
    torques: np.ndarray
    body_pos: np.ndarray
    reference_pos: np.ndarray
    object_pos: np.ndarray
    joint_pos: np.ndarray
    terminated: bool


@dataclass
class ProbeSamples:
    """Per alive world and step: the policy's layers, the true contact per body, the commanded label."""

    layers: dict[str, list[np.ndarray]]
    contact: list[np.ndarray]
    reference: list[np.ndarray]
    episode: list[np.ndarray]


def record_episodes(
    env,
    policy: Callable,
    *,
    seed: int = 0,
    probe_module=None,
    probes: ProbeSamples | None = None,
    episode_offset: int = 0,
) -> list[EpisodeLog]:
    """One episode in every world of ``env`` (a tracking env), recorded step by step. With
    ``probe_module`` (the actor: a torch module, or an ``OnnxActor`` made with ``record_layers``) and
    ``probes``, also its activations per alive world and step, with the true contact per body (any
    part) and the commanded label per body at that state."""
    from contactmimic.assets.g1.robot import joint_order
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

    torch.manual_seed(seed)
    env.generator.manual_seed(seed)
    n = env.num_envs
    joints = joint_order()
    torque_cols = env.sensors.columns([sensor_names.actuatorfrc(j) for j in joints])
    joint_cols = env.sensors.columns([sensor_names.jointpos(j) for j in joints])
    pos_cols = env.sensors.columns([sensor_names.framepos(b) for b in TRACKED_BODIES])
    free = [
        int(env.model.jnt_qposadr[j])
        for j in range(env.model.njnt)
        if env.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and prop_of_free_joint(env.model.joint(j).name)
    ]
    with torch.inference_mode():
        obs = env.reset()
        steps: list[dict] = []
        alive = torch.ones(n, dtype=torch.bool)
        ended_by_fall = torch.zeros(n, dtype=torch.bool)
        recorder = None
        if probe_module is not None:
            from contactmimic.eval.probes import ActivationRecorder
            from contactmimic.runs.policy_file import OnnxActor

            recorder = probe_module if isinstance(probe_module, OnnxActor) else ActivationRecorder(probe_module)
        while alive.any():
            actions = policy(obs)
            if recorder is not None:
                rows = alive.numpy()
                for name, chunks in recorder.layers.items():
                    probes.layers.setdefault(name, []).append(chunks.pop()[rows])
                probes.contact.append(env.contact.labels.any(dim=2).numpy()[rows])
                probes.reference.append(env.commands["contact"].any(dim=2).numpy()[rows])
                probes.episode.append(np.flatnonzero(rows) + episode_offset)
            obs, _, dones, extras = env.step(actions)
            ended = dones & alive
            ended_by_fall |= ended & ~extras["time_outs"]
            live = alive & ~ended  # worlds that ended were reset inside step(): their state is the next episode's
            if live.any():
                m = motion_command(env).state
                qpos = env.sim.qpos
                steps.append(
                    {
                        "live": live.clone(),
                        "commanded": env.commands["contact"].clone(),
                        "original": m.labels[m.local_time].clone(),
                        "measured": env.contact.labels.clone(),
                        "forces": env.contact.forces.clone(),
                        "torques": env.sensordata[:, torque_cols].clone(),
                        "body_pos": env.sensordata[:, pos_cols].view(n, -1, 3).clone(),
                        "reference_pos": m.body_pos[m.time].clone(),
                        "object_pos": (
                            torch.stack([qpos[:, a : a + 3] for a in free], dim=1) if free else torch.zeros(n, 0, 3)
                        ),
                        "joint_pos": env.sensordata[:, joint_cols].clone(),
                    }
                )
            alive &= ~dones
        if recorder is not None:
            recorder.close()
    logs = []
    for w in range(n):
        rows = [s for s in steps if s["live"][w]]
        check(len(rows) > 0, "record_episodes: a world ended on its first step; nothing to measure.")
        get = lambda key, w=w, rows=rows: np.stack([r[key][w].numpy() for r in rows])  # noqa: E731
        logs.append(
            EpisodeLog(
                commanded=get("commanded"),
                original=get("original"),
                measured=get("measured"),
                forces=get("forces"),
                torques=get("torques"),
                body_pos=get("body_pos"),
                reference_pos=get("reference_pos"),
                object_pos=get("object_pos"),
                joint_pos=get("joint_pos"),
                terminated=bool(ended_by_fall[w]),
            )
        )
    return logs


PART_METRIC = "contact_steps_part:"
"""``contact_steps_part:NAME``: the share of steps in contact on the clip's pairs with part NAME (the
pairs it puts in contact during the episode), per part the clip touches; what a one-part "off"
condition (``original-off:PART``) is read by, beside the same figure with the command on."""


def episode_metrics(
    log: EpisodeLog, *, dt: float, joint_names, root: int = 0, part_names: tuple[str, ...] = ()
) -> dict[str, float]:
    t = len(log.commanded)
    flat = lambda a: a.reshape(t, 1, -1)  # noqa: E731  (every (body, part) pair as one)
    prf = metrics.contact_precision_recall_f1(flat(log.commanded), flat(log.measured))
    glob, rel = metrics.mpjpe(log.body_pos, log.reference_pos, root)
    disp = float(metrics.object_displacement(log.object_pos).mean()) if log.object_pos.shape[1] else float("nan")
    lift = float(metrics.object_lift(log.object_pos).max()) if log.object_pos.shape[1] else float("nan")
    return {
        "contact_f1": float(prf["f1"][0]),
        "contact_precision": float(prf["precision"][0]),
        "contact_recall": float(prf["recall"][0]),
        "contact_bodies": float(metrics.contact_bodies_made(log.original, log.measured)),
        "contact_steps": float(log.measured.reshape(t, -1).any(axis=1).mean()),
        **_steps_by_pairs(log),
        "contact_impulse": float(metrics.contact_impulse(log.forces, dt).sum()),
        "key_torque": metrics.mean_key_joint_torque(log.torques, joint_names),
        "mpjpe_global_mm": glob,
        "mpjpe_root_mm": rel,
        "object_displacement": disp,
        "object_lift": lift,
        "terminated": float(log.terminated),
        "joint_jerk": metrics.joint_jerk(log.joint_pos, dt) if t >= 4 else float("nan"),
        "length": float(t),
        **_steps_by_part(log, part_names),
    }


def _steps_by_part(log: EpisodeLog, part_names: tuple[str, ...]) -> dict[str, float]:
    """``PART_METRIC + name`` per part the clip's labels ever touch (NaN in an episode whose frames
    put nothing on it)."""
    out = {}
    t = len(log.measured)
    for k, name in enumerate(part_names):
        motion = log.original[:, :, k].any(axis=0)  # (B,) the bodies the clip puts on this part
        out[PART_METRIC + name] = (
            float(log.measured[:, motion, k].reshape(t, -1).any(axis=1).mean()) if motion.any() else float("nan")
        )
    return out


def _steps_by_pairs(log: EpisodeLog) -> dict[str, float]:
    """The share of steps in contact split by pair: on the pairs the reference puts in contact
    during the episode (what the command switches; NaN where it puts none in contact) and on every
    other pair (a body the motion never puts on a part: a torso lying on the table)."""
    t = len(log.measured)
    motion = log.original.reshape(t, -1).any(axis=0)  # (B * P,)
    measured = log.measured.reshape(t, -1)
    on_motion = float(measured[:, motion].any(axis=1).mean()) if motion.any() else float("nan")
    return {"contact_steps_motion": on_motion, "contact_steps_other": float(measured[:, ~motion].any(axis=1).mean())}


def summarize(by_seed: list[list[dict]]) -> dict:
    """Per metric: mean and 95 % CI over seeds and episodes (episodes where it is undefined left out)."""
    out = {}
    parts = sorted({k for eps in by_seed for e in eps for k in e if k.startswith(PART_METRIC)})
    for metric in (*METRICS, *parts):
        groups = [[e[metric] for e in eps if np.isfinite(e.get(metric, np.nan))] for eps in by_seed]
        out[metric] = bootstrap_mean(groups).as_dict() if any(groups) else None
    return out


def trained_task(checkpoint: str | Path) -> tuple[str, dict]:
    """(task id, the run's task overrides that shape its policy's env: observations, actions) of a
    checkpoint or an exported ONNX policy, so the evaluation builds the env the policy was trained in
    (``state_estimation=False``, ``action_mode='reference'``, ...), not the task's defaults."""
    from contactmimic.runs.policy_file import policy_task, replay_overrides

    task, overrides, _ = policy_task(checkpoint)
    return task, replay_overrides(overrides)


def condition_env(
    checkpoint: str | Path,
    condition: str,
    *,
    episodes: int,
    num_threads: int | None = None,
    start: str = "kicked",
    record_layers: bool = False,
    lead_in_s: float | None = None,
):
    """(task, env, actor): the task one policy file (ONNX or torch checkpoint) was trained on, the
    protocol's env for it and ``condition`` (``episodes`` worlds, the training's settings, no
    randomization, clean observations), and the actor that runs it. ``lead_in_s`` (a library
    motion's): the clip's first frame held that long (``motion.lead_in``) instead of as trained."""
    from contactmimic.envs.env import ContactEnv
    from contactmimic.registry import make_env_cfg
    from contactmimic.rl.runner import actor_from_checkpoint

    task, trained = trained_task(checkpoint)
    overrides = trained | {"start_noise": start, "randomize": False} | CLEAN_OBSERVATIONS
    if lead_in_s is not None:
        overrides["lead_in_s"] = lead_in_s
    env = ContactEnv(
        make_env_cfg(
            task, num_envs=episodes, num_threads=num_threads, **overrides, augment=AugmentCfg(condition=condition)
        )
    )
    actor = (
        policy_actor(checkpoint, env, record_layers=record_layers)
        if str(checkpoint).endswith(".onnx")
        else actor_from_checkpoint(checkpoint, env)
    )
    return task, env, actor


def evaluate_contact(
    methods: dict[str, list[str]],
    *,
    episodes: int = 16,
    conditions=CONDITIONS,
    num_threads: int | None = None,
    progress: Callable[[str], None] | None = None,
    probes: bool = False,
    start: str = "kicked",
    lead_in_s: float | None = None,
) -> dict:
    """Run the protocol: ``methods[name]`` lists that method's checkpoints, one per training seed.
    ``probes``: also fit linear probes of every layer of each method's actor for each body's true
    contact, over all its evaluation rollouts (``eval.probes``). ``start``: the episodes' start noise
    (``tasks.humanoid.config.START_NOISE``): ``kicked``, training's (the protocol's default), or
    ``still``, mjlab's play mode. ``lead_in_s``: every policy's clip with its first frame held that
    long (``motion.lead_in``; None: as each was trained)."""
    from contactmimic.assets.g1.robot import joint_order
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

    check(bool(methods) and all(methods.values()), "evaluate_contact: give each method at least one checkpoint.")
    from contactmimic.tasks.humanoid.config import START_NOISE

    if start not in START_NOISE:
        raise ConfigError(f"unknown start {start!r}; valid: {sorted(START_NOISE)}.")
    for c in conditions:
        split_condition(c)  # one line naming the valid forms
    from contactmimic.eval.probes import probe_layers

    results, tasks, probe_results = [], {}, {}
    for name, checkpoints in methods.items():
        samples = ProbeSamples(layers={}, contact=[], reference=[], episode=[]) if probes else None
        offset = 0
        body_names = None
        for condition in conditions:
            by_seed = []
            for checkpoint in checkpoints:
                tasks[name], env, actor = condition_env(
                    checkpoint,
                    condition,
                    episodes=episodes,
                    num_threads=num_threads,
                    start=start,
                    record_layers=probes,
                    lead_in_s=lead_in_s,
                )
                body_names = list(env.contact_sensor.spec.bodies)
                logs = record_episodes(
                    env,
                    lambda obs, actor=actor: actor(obs),
                    seed=1000 + len(by_seed),
                    probe_module=actor if probes else None,
                    probes=samples,
                    episode_offset=offset,
                )
                offset += env.num_envs
                parts = motion_command(env).state.part_names
                by_seed.append(
                    [
                        episode_metrics(
                            log,
                            dt=env.step_dt,
                            joint_names=joint_order(),
                            root=TRACKED_BODIES.index("pelvis"),
                            part_names=parts,
                        )
                        for log in logs
                    ]
                )
                env.close()
            results.append(
                {"method": name, "condition": condition, "metrics": summarize(by_seed), "episodes_by_seed": by_seed}
            )
            if progress:
                progress(f"{name} {condition}")
        if probes:
            layers = {k: np.concatenate(v) for k, v in samples.layers.items()}
            probe_results[name] = probe_layers(
                layers,
                np.concatenate(samples.contact),
                np.concatenate(samples.episode),
                reference=np.concatenate(samples.reference),
                body_names=body_names,
            )
    return {
        "format": RESULTS_FORMAT,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "mujoco_version": mujoco.__version__,
        "torch_version": torch.__version__,
        "episodes": episodes,
        "start": start,
        **({} if lead_in_s is None else {"lead_in_s": lead_in_s}),
        "conditions": list(conditions),
        "tasks": tasks,
        "methods": {k: [str(c) for c in v] for k, v in methods.items()},
        "results": results,
        "probes": probe_results,
    }


def save_results(results: dict, path: str | Path) -> Path:
    return write_json(results, path)


def load_results(path: str | Path) -> dict:
    data = json.loads(Path(path).read_text())
    if data.get("format") != RESULTS_FORMAT:
        raise ConfigError(f"{path} is not a contact-evaluation result ({RESULTS_FORMAT}).")
    return data


REPORT_METRICS = (
    ("contact_f1", "contact F1", "{:.2f}"),
    ("contact_bodies", "motion's contacts made", "{:.1f}"),
    ("contact_steps", "steps in contact", "{:.2f}"),
    ("contact_steps_motion", "on the motion's pairs", "{:.2f}"),
    ("contact_steps_other", "on other pairs", "{:.2f}"),
    ("contact_impulse", "impulse (N s)", "{:.1f}"),
    ("key_torque", "key-joint torque (N m)", "{:.1f}"),
    ("mpjpe_global_mm", "MPJPE (mm)", "{:.0f}"),
    ("mpjpe_root_mm", "MPJPE root-rel. (mm)", "{:.0f}"),
    ("terminated", "terminations", "{:.2f}"),
    ("object_displacement", "object moved (m)", "{:.2f}"),
    ("object_lift", "object lifted (m)", "{:.2f}"),
)


def _cell(entry: dict | None, fmt: str) -> str:
    if entry is None:
        return "-"
    low, high = entry["ci95"]
    return f"{fmt.format(entry['mean'])} [{fmt.format(low)}, {fmt.format(high)}]"


PER_SEED_METRICS = (
    ("contact_steps_motion", "on the motion's pairs", "{:.2f}"),
    ("contact_steps_other", "on other pairs", "{:.2f}"),
    ("mpjpe_global_mm", "MPJPE (mm)", "{:.0f}"),
    ("terminated", "terminations", "{:.2f}"),
)


def _per_seed_lines(results: dict) -> list[str]:
    """Per method and seed (checkpoint), the episode means with the command on / off: a pooled CI
    over seeds hides whether every seed obeys or one seed carries the difference."""
    cells = {(r["method"], r["condition"]): r["episodes_by_seed"] for r in results["results"]}
    lines = []
    for keypoints in ("original", "inflated"):
        on, off = f"{keypoints}-on", f"{keypoints}-off"
        if on not in results["conditions"] or off not in results["conditions"]:
            continue
        lines += [
            f"## Per seed, keypoints of the {keypoints} clip (command on / off)",
            "",
            "| method | checkpoint | " + " | ".join(label for _, label, _ in PER_SEED_METRICS) + " |",
            "|---|---|" + "---:|" * len(PER_SEED_METRICS),
        ]
        for method, checkpoints in results["methods"].items():
            for seed, checkpoint in enumerate(checkpoints):
                values = []
                for key, _, fmt in PER_SEED_METRICS:
                    pair = []
                    for cond in (on, off):
                        episodes = cells.get((method, cond), [])
                        got = [
                            e[key]
                            for e in (episodes[seed] if seed < len(episodes) else [])
                            if e[key] is not None and np.isfinite(e[key])
                        ]
                        pair.append(fmt.format(float(np.mean(got))) if got else "-")
                    values.append(" / ".join(pair))
                name = "/".join(Path(checkpoint).parts[-2:])
                lines.append(f"| {method} | {name} | " + " | ".join(values) + " |")
        lines.append("")
    return lines


def _part_off_lines(results: dict) -> list[str]:
    """The one-part "off" conditions beside the command on (same keypoints): each part's pairs in
    contact, with the CIs, then the error and the falls."""
    rows = {(r["method"], r["condition"]): r["metrics"] for r in results["results"]}
    lines = []
    for keypoints in ("original", "inflated"):
        offs = [c for c in results["conditions"] if c.startswith(f"{keypoints}-off:")]
        if not offs:
            continue
        conds = [c for c in (f"{keypoints}-on", *offs) if c in results["conditions"]]
        parts = sorted(
            {
                k[len(PART_METRIC) :]
                for c in conds
                for m in results["methods"]
                for k, v in rows.get((m, c), {}).items()
                if k.startswith(PART_METRIC) and v
            }
        )
        lines += [
            f"## Keypoints of the {keypoints} clip, one part's contacts off",
            "",
            "Command `on` = the original's contacts; `off:PART` = the same except PART's, off. Cells: the "
            "share of steps with the clip's pairs on that part in contact.",
            "",
            "| method | command | "
            + " | ".join(f"on {p}" for p in parts)
            + " | on other pairs | MPJPE root-rel. (mm) | terminations |",
            "|---|---|" + "---:|" * (len(parts) + 3),
        ]
        for method in results["methods"]:
            for cond in conds:
                m = rows.get((method, cond))
                if m is None:
                    continue
                cells = [_cell(m.get(PART_METRIC + p), "{:.2f}") for p in parts]
                cells += [
                    _cell(m.get(key), fmt)
                    for key, fmt in (
                        ("contact_steps_other", "{:.2f}"),
                        ("mpjpe_root_mm", "{:.0f}"),
                        ("terminated", "{:.2f}"),
                    )
                ]
                lines.append(f"| {method} | {cond.split('-', 1)[1]} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


SUMMARY_COLUMNS = (
    ("contact_steps_motion", "the motion's pair", "{:.2f}"),
    ("contact_steps_other", "other pairs", "{:.2f}"),
    ("mpjpe_root_mm", "MPJPE root-rel. (mm)", "{:.0f}"),
    ("mpjpe_global_mm", "MPJPE global (mm)", "{:.0f}"),
    ("terminated", "terminated", "{:.2f}"),
)


def summary_table(results: dict) -> str:
    """A short markdown table: per method and condition, the share of steps in contact on the
    motion's pair and on other pairs, MPJPE and terminations (means over seeds and episodes)."""
    lines = [
        "| method | condition | " + " | ".join(c[1] for c in SUMMARY_COLUMNS) + " |",
        "|---|---|" + "---:|" * len(SUMMARY_COLUMNS),
    ]
    for r in results["results"]:
        cells = [
            fmt.format(r["metrics"][key]["mean"]) if r["metrics"].get(key) else "-" for key, _, fmt in SUMMARY_COLUMNS
        ]
        lines.append(f"| {r['method']} | {r['condition']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(results: dict, out_dir: str | Path) -> Path:
    """``report.md`` (the study's layout) and ``contact_f1.png`` in ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = {(r["method"], r["condition"]): r["metrics"] for r in results["results"]}
    methods = list(results["methods"])
    lines = [
        "# CONTACTMimic contact-controllability report",
        "",
        f"Tasks: {results['tasks']}. Episodes per cell and seed: {results['episodes']}. "
        f"Date {results['date']}, MuJoCo {results['mujoco_version']}. Start: "
        f"{results.get('start', 'kicked')} (kicked: training's root pose and velocity noise; still: "
        "mjlab's play mode, the joints' noise only).",
        "",
        "Means with 95 % hierarchical bootstrap CIs over seeds and episodes. Keypoints: of the original clip "
        "or of its inflated-geometry variant; command on = the original's contacts, off = none.",
        "",
    ]
    for keypoints in ("original", "inflated"):
        conds = [c for c in (f"{keypoints}-on", f"{keypoints}-off") if c in results["conditions"]]
        if not conds:
            continue
        lines += [
            f"## Keypoints of the {keypoints} clip",
            "",
            "| method | command | " + " | ".join(label for _, label, _ in REPORT_METRICS) + " |",
            "|---|---|" + "---:|" * len(REPORT_METRICS),
        ]
        for method in methods:
            for cond in conds:
                m = rows.get((method, cond), {})
                lines.append(
                    f"| {method} | {cond.split('-')[1]} | "
                    + " | ".join(_cell(m.get(key), fmt) for key, _, fmt in REPORT_METRICS)
                    + " |"
                )
        lines.append("")
    lines += _part_off_lines(results)
    lines += _per_seed_lines(results)
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    width = 0.8 / max(len(results["conditions"]), 1)
    for i, cond in enumerate(results["conditions"]):
        means, errs = [], [[], []]
        for method in methods:
            entry = rows.get((method, cond), {}).get("contact_f1")
            mean = entry["mean"] if entry else np.nan
            means.append(mean)
            errs[0].append(mean - entry["ci95"][0] if entry else 0.0)
            errs[1].append(entry["ci95"][1] - mean if entry else 0.0)
        ax.bar(np.arange(len(methods)) + i * width, means, width, yerr=errs, label=cond, capsize=3)
    ax.set_xticks(np.arange(len(methods)) + width * (len(results["conditions"]) - 1) / 2, methods)
    ax.set_ylabel("contact F1 against the command")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "contact_f1.png", dpi=120)
    plt.close(fig)
    lines += ["![contact F1](contact_f1.png)", ""]
    for method, layers in (results.get("probes") or {}).items():
        if not any(layers.values()):
            lines += [
                f"## Linear probes of {method}'s actor",
                "",
                "No body both touched and did not touch a prop in these rollouts: nothing to probe.",
                "",
            ]
            continue
        lines += [
            f"## Linear probes of {method}'s actor (true contact per body, held-out episodes)",
            "",
            "Class-balanced F1 of a logistic probe per layer, against chance (guessing at the training rate), "
            "the commanded label as the predictor, and the probe refit on shuffled labels.",
            "",
            "| layer | body | probe F1 | chance | commanded label | shuffled | test positives |",
            "|---|---|---:|---:|---:|---:|---:|",
        ]
        for layer, bodies in layers.items():
            for body, r in bodies.items():
                ref = "-" if r["reference"] is None else f"{r['reference']:.2f}"
                lines.append(
                    f"| {layer} | {body} | {r['f1']:.2f} | {r['chance']:.2f} | {ref} | {r['shuffled']:.2f} | "
                    f"{r['positives_test']} |"
                )
        lines.append("")
    report = out / "report.md"
    report.write_text("\n".join(lines))
    return report


def render_on_off(
    checkpoint: str | Path,
    out: str | Path,
    *,
    keypoints: str = "original",
    width: int = 480,
    height: int = 360,
    fps: int = 25,
    num_threads: int | None = None,
    start: str = "kicked",
) -> int:
    """An mp4 of one episode of ``checkpoint``'s policy with the command on (left) and off (right),
    the same keypoints (``original`` or ``inflated``) and start; returns the number of frames.
    ``start`` is the protocol's (``evaluate_contact``'s): a video beside a still-start table shows a
    still-start episode, not one of training's kicks (which may fall in its first second)."""
    from contactmimic.envs.env import ContactEnv
    from contactmimic.registry import make_env_cfg
    from contactmimic.tasks.humanoid.config import START_NOISE
    from contactmimic.video import make_renderer, write_mp4

    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"the video must be an .mp4 file, got {out}.")
    if start not in START_NOISE:
        raise ConfigError(f"unknown start {start!r}; valid: {sorted(START_NOISE)}.")
    task, trained = trained_task(checkpoint)
    envs = [
        ContactEnv(
            make_env_cfg(
                task,
                num_envs=1,
                num_threads=num_threads,
                **(trained | {"start_noise": start}),
                randomize=False,
                **CLEAN_OBSERVATIONS,
                augment=AugmentCfg(condition=f"{keypoints}-{cmd}"),
            )
        )
        for cmd in ("on", "off")
    ]
    actors = [policy_actor(checkpoint, env) for env in envs]
    datas = [mujoco.MjData(env.model) for env in envs]
    renderers = [make_renderer(env.model, width, height) for env in envs]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    # from the robot's right (MuJoCo's azimuth 90 looks along +y): the body, its wrist and the board in profile
    camera.distance, camera.azimuth, camera.elevation = 2.6, 90.0, -10.0
    every = max(1, round(1.0 / (fps * envs[0].step_dt)))
    frames = []
    with torch.inference_mode():
        obs = []
        for env in envs:
            env.generator.manual_seed(0)
            obs.append(env.reset())
        done = [False, False]
        step = 0
        while not all(done) and step < envs[0].max_episode_length:
            images = []
            for i, env in enumerate(envs):
                if not done[i]:
                    obs[i], _, dones, _ = env.step(actors[i](obs[i]))
                    done[i] = bool(dones[0])
                if step % every == 0:
                    datas[i].qpos[:] = env.sim.qpos[0].numpy()
                    mujoco.mj_forward(env.model, datas[i])
                    camera.lookat[:] = datas[i].body("pelvis").xpos * np.array([1.0, 1.0, 0.0]) + np.array([0, 0, 0.6])
                    renderers[i].update_scene(datas[i], camera)
                    images.append(renderers[i].render().copy())
            if images:
                frames.append(np.concatenate(images, axis=1))
            step += 1
    for renderer, env in zip(renderers, envs, strict=True):
        renderer.close()
        env.close()
    write_mp4(frames, out, fps)
    return len(frames)
