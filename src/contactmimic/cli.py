"""The ``contactmimic`` command: tyro subcommands over config dataclasses.

    contactmimic list                         task ids, one per line, then the description
    contactmimic bench sim TASK [--num-envs 64 --num-threads 2 --json]
    contactmimic render OBJECT --out FILE.mp4 [--still FILE.png]
    contactmimic object import PATH --joint NAME --handle NAME --out DIR
    contactmimic demo export --out DIR [--objects NAME ...]
    contactmimic train TASK [--method pica] [--iterations 150] [--num-envs 64] [--resume RUN_DIR]
    contactmimic eval --checkpoint PATH [--episodes 20] [--stochastic]
    contactmimic export CHECKPOINT --onnx [--out FILE.onnx]
    contactmimic bench train TASK [--num-envs 64] [--iterations 2] [--methods pica state_only ...]
    contactmimic bench dragmesh [--preset full|demo] [--objects ...] [--seeds ...] [--out DIR] [--executor ray]
    contactmimic bench contactmimic [--motion sit_and_squat] [--seeds 0 1 2] [--out DIR] [--executor ray]
    contactmimic play --checkpoint PATH --object NAME [--damping 4] [--out FILE.mp4]
    contactmimic motion import FILE --out CLIP.npz
    contactmimic motion author NAME | --all [--out DIR]
    contactmimic motion view CLIP [--out FILE.mp4]
    contactmimic eval-contact --method NAME=CKPT[,CKPT] ... [--episodes 16] [--out DIR]
    contactmimic deploy POLICY.onnx --clip CLIP.npz | --motion NAME [--switch 100:pelvis=off] [--video F.mp4]
"""

from __future__ import annotations

import json
import logging
import os
import sys
from dataclasses import dataclass
from pathlib import Path

# MuJoCo picks its GL backend when first imported; headless machines render through EGL
os.environ.setdefault("MUJOCO_GL", "egl")

import tyro

from contactmimic.atomic import write_json
from contactmimic.bench.contactmimic import ContactMimicCfg
from contactmimic.errors import ConfigError


@dataclass(frozen=True)
class ListTasks:
    """List the registered task ids."""


@dataclass(frozen=True)
class BenchSim:
    """Env steps/s of TASK against raw MuJoCo stepping of the same model, in one run."""

    task: tyro.conf.Positional[str]
    """Task id (see `contactmimic list`)."""
    num_envs: int = 64
    """Parallel worlds."""
    num_threads: int = 2
    """Threads stepping the worlds (for both the env and the raw baseline)."""
    steps: int = 300
    """Control steps per round."""
    rounds: int = 5
    """Interleaved measurement rounds; medians are reported."""
    mechanisms: bool = True
    """Also measure mujoco.rollout and a Python thread pool as stepping mechanisms (cpu backend)."""
    backend: str = "cpu"
    """Physics backend: 'cpu' (MuJoCo C engine) or 'warp' (MuJoCo Warp; the [gpu] extra)."""
    device: str = "cpu"
    """Device of the warp backend: 'cuda', 'cuda:N' or 'cpu' (Warp's CPU device, slow)."""
    json: bool = False
    """Print one JSON object (else a short summary)."""


@dataclass(frozen=True)
class Render:
    """Replay an object's opening demo physically and write an mp4 (and optionally a PNG still)."""

    object: tyro.conf.Positional[str]
    """A default object name (e.g. drawer_wide) or an imported object directory."""
    out: str = "demo.mp4"
    still: str | None = None
    width: int = 640
    height: int = 360
    fps: int = 25


@dataclass(frozen=True)
class ObjectImport:
    """Import an articulated object (an MJCF file, or a GAPartNet / PartNet-Mobility folder)."""

    path: tyro.conf.Positional[str]
    """An MJCF .xml file, or a folder with mobility_annotation_gapartnet.urdf or mobility.urdf."""
    handle: str
    """The handle: a geom, body or site name (MJCF), or a URDF link name."""
    out: str
    """Directory to write the object to (object.xml, object.json, meshes)."""
    joint: str | None = None
    """The target joint (a name in the MJCF, or a URDF joint name); default: the part with the
    largest motion range."""
    cache: str | None = None
    """Cache of convex decompositions (default: ~/.cache/contactmimic/coacd)."""


@dataclass(frozen=True)
class DemoExport:
    """Export the pure-geometry opening demos (hand qpos, part angle, handle pose per frame)."""

    out: str
    """Directory for <object>.npz files and index.json."""
    objects: tuple[str, ...] = ()
    """Default object names or imported directories (default: the seven default objects)."""


@dataclass(frozen=True)
class Train:
    """Train a policy with PPO (rsl_rl) on TASK; resume a run with --resume RUN_DIR (or a checkpoint)."""

    task: tyro.conf.Positional[str]
    method: str = "pica"
    """pica, state_only, flat_history, gru, transformer, gla_no_pica, pica_no_gla."""
    iterations: int = 150
    """Total iterations of the run (a resumed run continues up to this count)."""
    num_envs: int = 64
    num_steps_per_env: int = 32
    learning_rate: float = 3e-4
    seed: int = 0
    save_interval: int = 25
    num_threads: int | None = None
    runs: str = "runs"
    """Root of the run directories."""
    resume: str | None = None
    set: tuple[str, ...] = ()
    """Task config overrides KEY=VALUE (JSON values), e.g. state_estimation=false for a deployable policy."""
    backend: str = "cpu"
    """Physics backend: 'cpu' (MuJoCo C engine) or 'warp' (MuJoCo Warp, the [gpu] extra)."""
    device: str = "cpu"
    """Device of the warp backend and of PPO: 'cuda', 'cuda:N' or 'cpu'."""
    gpus: int = 1
    """GPUs on this node: N > 1 re-runs this command under torchrun, one process per GPU (warp backend)."""


@dataclass(frozen=True)
class Eval:
    """Roll out a checkpoint's policy and print episode statistics as JSON (also saved in the run)."""

    checkpoint: str
    episodes: int = 20
    num_envs: int = 16
    stochastic: bool = False
    """Sample actions instead of taking the mean."""
    task: str | None = None
    """Evaluate on another task than the one trained on (same observation and action shapes)."""


@dataclass(frozen=True)
class Export:
    """Export a checkpoint's policy (history encoder included) with its metadata."""

    checkpoint: tyro.conf.Positional[str]
    onnx: bool = True
    out: str | None = None


@dataclass(frozen=True)
class BenchTrain:
    """Wall time per PPO iteration of each method on TASK, split into collection and update."""

    task: tyro.conf.Positional[str]
    num_envs: int = 64
    iterations: int = 2
    num_steps_per_env: int = 32
    methods: tuple[str, ...] = ("state_only", "flat_history", "gru", "transformer", "gla_no_pica", "pica_no_gla",
                                "pica")
    num_threads: int | None = None


@dataclass(frozen=True)
class BenchDragmesh:
    """Train every method, evaluate with the baselines at damping x1/x2/x4, write JSON, report, video.
    Re-running the same command continues an interrupted run."""

    preset: str = "full"
    """'full' (7 objects x 7 methods x 3 seeds, 150 iterations) or 'demo' (make demo)."""
    objects: tuple[str, ...] | None = None
    methods: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    iterations: int | None = None
    num_envs: int | None = None
    episodes: int | None = None
    out: str | None = None
    workers: int | None = None
    over_all: bool | None = None
    """One policy per method and seed trained over all objects (open-all) instead of one per object."""
    executor: str | None = None
    """'local' processes (default) or 'ray' tasks (the [ray] extra; --ray-address to join a cluster)."""
    ray_address: str | None = None
    curve: bool | None = None
    """Run every saved checkpoint once per object (success by training iteration; default on)."""


@dataclass(frozen=True)
class Play:
    """Render one episode of a trained policy to mp4, with the opening and contact force drawn on it."""

    checkpoint: str
    object: str
    damping: float = 1.0
    out: str = "play.mp4"
    stochastic: bool = False


@dataclass(frozen=True)
class MotionImport:
    """Convert a motion file (BeyondMimic/mjlab .npz, LAFAN-style G1 .csv, GMR .pkl, or a HUMOTO sequence:
    its directory or .pkl, retargeted to the G1) into a contactmimic clip; with props, derive its
    contact labels and contact points from the geometry (a HUMOTO sequence needs a prop named after
    each of its objects, e.g. --prop chair:name=chair01,height=0.45, placed by the sequence)."""

    path: tyro.conf.Positional[str]
    out: str
    """The clip to write (.npz)."""
    prop: tuple[str, ...] = ()
    """Props the motion interacts with, each KIND[:field=value,...][@x,y,z]: a parametric chair, table,
    whiteboard or box (PropCfg fields, e.g. chair:height=0.32,depth=0.3), placed at x,y,z unless the
    file carries that object's poses (name = kind unless name=... is given)."""


@dataclass(frozen=True)
class MotionAuthor:
    """Solve a library motion (or all ten) with IK and write the clip, its inflated-geometry variant
    (``NAME_inflated.npz``) and the checks (label/sensor agreement, foot sliding, penetration) as JSON."""

    name: tyro.conf.Positional[str | None] = None
    """A library motion; omit with --all."""
    all: bool = False
    out: str = "motions"
    inflated: bool = True
    """Also write the inflated-geometry variant."""


@dataclass(frozen=True)
class MotionView:
    """Render a clip (.npz) to mp4, contact bodies drawn red while their label is on."""

    clip: tyro.conf.Positional[str]
    out: str = "motion.mp4"
    width: int = 640
    height: int = 480


@dataclass(frozen=True)
class EvalContact:
    """The contact-controllability protocol: each method's checkpoints under the 4 conditions (original
    or inflated keypoints x command on or off); writes results.json, report.md and a plot."""

    method: tuple[str, ...]
    """NAME=CHECKPOINT[,CHECKPOINT...] (one checkpoint per training seed), e.g. contactmimic=runs/a/model_99.pt."""
    episodes: int = 16
    out: str = "runs/contact_eval"
    conditions: tuple[str, ...] = ("original-on", "original-off", "inflated-on", "inflated-off")
    num_threads: int | None = None
    probes: bool = False
    """Also fit linear probes of every actor layer for each body's true contact."""
    video: bool = False
    """Also render the first method's policy with the command on (left) and off (right): on_off.mp4."""


@dataclass(frozen=True)
class Deploy:
    """Run an exported ONNX tracking policy in plain MuJoCo as the robot runs it (own 1 kHz PD, IMU and
    encoder observations), optionally switching contact commands mid-episode; prints a JSON summary."""

    policy: tyro.conf.Positional[str]
    """The exported policy (.onnx, from `contactmimic export`), trained with state_estimation=False."""
    clip: str | None = None
    """A clip file; or --motion."""
    motion: str | None = None
    """A library motion (authored on the fly)."""
    steps: int | None = None
    """Control steps (default: the clip's length)."""
    switch: tuple[str, ...] = ()
    """STEP:BODY=on|off|clip, e.g. 100:pelvis=off."""
    video: str | None = None
    """Also write an mp4 of the command as in the clip (left) against every command off (right)."""


@dataclass(frozen=True)
class DatasetValidate:
    """Check a LeRobotDataset v3.0 visual-tactile dataset; prints every problem found (exit 1 if any)."""

    path: tyro.conf.Positional[str]


@dataclass(frozen=True)
class DatasetSynth:
    """Simulate a visual-tactile dataset: towel and sponge, strong and weak pressure, N episodes each."""

    out: str
    episodes: int = 2
    """Episodes per task (4 tasks: Towel/Sponge x Strong/Weak)."""
    seconds: float = 4.0
    render: bool = True
    """Render the egocentric and third-person cameras (needs offscreen GL)."""
    width: int = 848
    height: int = 480
    seed: int = 0


@dataclass(frozen=True)
class DatasetView:
    """Render an episode (cameras and tactile heatmaps) to mp4, and the dataset's per-task tactile summary."""

    path: tyro.conf.Positional[str]
    episode: int = 0
    out: str = "episode.mp4"
    summary: str | None = None
    """Also write the per-task tactile-intensity plot (PNG) here."""


@dataclass(frozen=True)
class BenchDataset:
    """Frames/s of the visual-tactile generator (with and without rendering) and of the reader, as JSON."""

    seconds: float = 2.0
    """Episode length for the generator without rendering (4 episodes: each task once)."""
    render_seconds: float = 1.0
    width: int = 848
    height: int = 480


@dataclass(frozen=True)
class BenchAct:
    """ACT-Dense against ACT-Sparse on a visual-tactile dataset: held-out action MAE and t-SNE silhouettes."""

    dataset: tyro.conf.Positional[str]
    out: str = "runs/act"
    steps: int = 1000
    eval_every: int = 250
    seeds: tuple[int, ...] = (0, 1, 2)
    tactile: str = "image"
    """image (touch as an extra view through the backbone) or token."""
    study: bool = False
    """The study's full configuration (848 x 480, chunk 100, 100K steps: a GPU run) instead of the CPU one."""


COMMANDS: dict[tuple[str, ...], type] = {
    ("bench", "contactmimic"): ContactMimicCfg,
    ("bench", "act"): BenchAct,
    ("bench", "dataset"): BenchDataset,
    ("dataset", "validate"): DatasetValidate,
    ("dataset", "synth"): DatasetSynth,
    ("dataset", "view"): DatasetView,
    ("motion", "import"): MotionImport,
    ("eval-contact",): EvalContact,
    ("deploy",): Deploy,
    ("motion", "author"): MotionAuthor,
    ("motion", "view"): MotionView,
    ("bench", "dragmesh"): BenchDragmesh,
    ("play",): Play,
    ("train",): Train,
    ("eval",): Eval,
    ("export",): Export,
    ("bench", "train"): BenchTrain,
    ("list",): ListTasks,
    ("bench", "sim"): BenchSim,
    ("render",): Render,
    ("object", "import"): ObjectImport,
    ("demo", "export"): DemoExport,
}
"""Subcommand words -> the dataclass tyro parses the rest of the command line into."""


def _parse(argv: list[str]):
    """Pick the subcommand by its leading words, then let tyro parse its dataclass."""
    for words, cls in COMMANDS.items():
        if tuple(argv[: len(words)]) == words:
            return tyro.cli(cls, args=argv[len(words):], prog="contactmimic " + " ".join(words))
    shown = ", ".join(" ".join(w) for w in COMMANDS)
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0)
    got = " ".join(argv[:2]) if argv else "(nothing)"
    print(f"contactmimic: error: unknown command {got!r}. Commands: {shown}.", file=sys.stderr)
    raise SystemExit(2)


def _render(cmd: Render) -> int:
    from contactmimic.eval.render import RenderUnavailableError, render_demo

    try:
        result = render_demo(cmd.object, cmd.out, width=cmd.width, height=cmd.height, fps=cmd.fps, still=cmd.still)
    except RenderUnavailableError as err:
        print(f"contactmimic: error: {err}", file=sys.stderr)
        return 3
    print(json.dumps({"video": str(result.video), "frames": result.frames, "final_opening": result.final_opening,
                      "still": None if result.still is None else str(result.still)}))
    return 0


def _import(cmd: ObjectImport) -> int:
    from contactmimic.assets.articulated.importer import import_object

    report = import_object(cmd.path, joint=cmd.joint, handle=cmd.handle, out=cmd.out, cache=cmd.cache)
    print(json.dumps(report))
    return 0


def _learning(cmd) -> int:
    if isinstance(cmd, Train):
        from contactmimic.rl.configs import TrainCfg
        from contactmimic.runs.train import train

        cfg = TrainCfg(method=cmd.method, iterations=cmd.iterations, num_steps_per_env=cmd.num_steps_per_env,
                       learning_rate=cmd.learning_rate, seed=cmd.seed, save_interval=cmd.save_interval)
        if cmd.resume is None:
            from contactmimic import registry

            registry.get_task(cmd.task)
        overrides = {}
        for item in cmd.set:
            key, eq, value = item.partition("=")
            if not eq or not key:
                raise ConfigError(f"train: --set takes KEY=VALUE, got {item!r}.")
            try:
                overrides[key] = json.loads(value)
            except json.JSONDecodeError:
                overrides[key] = value
        from contactmimic.rl.distributed import current_rank, launch

        if cmd.gpus < 1:
            raise ConfigError(f"train: --gpus must be >= 1, got {cmd.gpus}.")
        if cmd.gpus > 1 and not current_rank().distributed:
            return launch(_ARGV, cmd.gpus)
        run_dir = train(cmd.task, cfg, num_envs=cmd.num_envs, num_threads=cmd.num_threads, runs_root=cmd.runs,
                        resume=cmd.resume, task_overrides=overrides or None, backend=cmd.backend, device=cmd.device)
        if run_dir is not None:  # rank 0 (or the only process)
            print(json.dumps({"run_dir": str(run_dir)}))
        return 0
    if isinstance(cmd, Eval):
        from pathlib import Path

        from contactmimic.runs.evaluate import evaluate

        result = evaluate(cmd.checkpoint, episodes=cmd.episodes, num_envs=cmd.num_envs, stochastic=cmd.stochastic,
                          task=cmd.task)
        stem = Path(cmd.checkpoint).stem + ("_stochastic" if cmd.stochastic else "_mean")
        write_json(result, Path(cmd.checkpoint).parent / "eval" / f"{stem}.json", indent=2)
        print(json.dumps(result))
        return 0
    if isinstance(cmd, Export):
        from contactmimic.runs.export import export_onnx

        if not cmd.onnx:
            raise ConfigError("export: only --onnx is supported.")
        print(json.dumps({"onnx": str(export_onnx(cmd.checkpoint, cmd.out))}))
        return 0
    from contactmimic.bench.train import bench_train

    print(json.dumps(bench_train(task=cmd.task, num_envs=cmd.num_envs, iterations=cmd.iterations,
                                 num_steps_per_env=cmd.num_steps_per_env, methods=cmd.methods,
                                 num_threads=cmd.num_threads)))
    return 0


def _run(cmd) -> int:
    from contactmimic import registry

    if isinstance(cmd, ListTasks):
        for task_id in registry.task_ids():
            print(f"{task_id}\t{registry.get_task(task_id).description}")
        return 0
    if isinstance(cmd, Render):
        return _render(cmd)
    if isinstance(cmd, ObjectImport):
        return _import(cmd)
    if isinstance(cmd, Train | Eval | Export | BenchTrain):
        return _learning(cmd)
    if isinstance(cmd, ContactMimicCfg):
        from contactmimic.bench.contactmimic import run_contactmimic

        print(json.dumps(run_contactmimic(cmd)))
        return 0
    if isinstance(cmd, BenchDragmesh):
        from contactmimic.bench.dragmesh import preset, run_dragmesh

        cfg = preset(cmd.preset, objects=cmd.objects, methods=cmd.methods, seeds=cmd.seeds,
                     iterations=cmd.iterations, num_envs=cmd.num_envs, episodes=cmd.episodes, out=cmd.out,
                     workers=cmd.workers, over_all=cmd.over_all, executor=cmd.executor, ray_address=cmd.ray_address,
                     curve=cmd.curve)
        try:
            written = run_dragmesh(cfg, command="contactmimic " + " ".join(sys.argv[1:]))
        except KeyboardInterrupt:
            print(f"contactmimic: interrupted; finished jobs are kept under {cfg.out} and the same command "
                  "continues from them.", file=sys.stderr)
            return 130
        print(written.pop("table"))
        print(json.dumps(written))
        return 0
    if isinstance(cmd, BenchAct):
        from dataclasses import replace as _replace

        from contactmimic.tactile.bench import CPU_CONFIG, STUDY_CONFIG, run_act_bench

        base = STUDY_CONFIG if cmd.study else _replace(CPU_CONFIG, steps=cmd.steps, eval_every=cmd.eval_every)
        result = run_act_bench(cmd.dataset, cmd.out, _replace(base, seeds=tuple(cmd.seeds), tactile=cmd.tactile))
        print(json.dumps({"out": cmd.out, "summary": result["summary"]}))
        return 0
    if isinstance(cmd, BenchDataset):
        from contactmimic.bench.dataset import bench_dataset

        print(json.dumps(bench_dataset(seconds=cmd.seconds, render_seconds=cmd.render_seconds, width=cmd.width,
                                       height=cmd.height)))
        return 0
    if isinstance(cmd, DatasetSynth):
        from contactmimic.tactile.synth import SynthCfg, synth_dataset

        cfg = SynthCfg(seconds=cmd.seconds, render=cmd.render, width=cmd.width, height=cmd.height)
        print(json.dumps(synth_dataset(cmd.out, cmd.episodes, cfg, seed=cmd.seed)))
        return 0
    if isinstance(cmd, DatasetView):
        from contactmimic.tactile.dataset import Dataset
        from contactmimic.tactile.viz import episode_video, summary_plot

        ds = Dataset.open(cmd.path)
        result = {"video": str(episode_video(ds, cmd.episode, cmd.out))}
        if cmd.summary:
            result["summary"] = {"plot": cmd.summary, "intensity_by_task": summary_plot(ds, cmd.summary)}
        print(json.dumps(result))
        return 0
    if isinstance(cmd, DatasetValidate):
        from contactmimic.tactile.validate import validate

        report = validate(cmd.path)
        print(json.dumps(report, indent=1))
        return 0 if report["ok"] else 1
    if isinstance(cmd, MotionImport):
        from dataclasses import asdict

        from contactmimic.assets.g1.robot import g1_spec
        from contactmimic.motion.importers import import_motion
        from contactmimic.motion.kinematics import Robot

        if not cmd.out.endswith(".npz"):
            raise ConfigError(f"motion import: --out must be an .npz file, got {cmd.out}.")
        from contactmimic.motion.humoto import import_humoto, is_humoto

        if is_humoto(cmd.path):
            from contactmimic.motion.scene import label_summary, parse_prop

            props = {p.body_name: p for p, _ in (parse_prop(text) for text in cmd.prop)}
            clip = import_humoto(cmd.path, props)
            clip.save(cmd.out)
            print(json.dumps({"out": cmd.out, "duration_s": clip.duration, "format": "humoto",
                              "derived": [label_summary(clip)]}))
            return 0
        clip, report = import_motion(cmd.path, Robot.from_model(g1_spec().compile()))
        if cmd.prop:
            from contactmimic.motion.scene import label_clip, label_summary, parse_prop

            parsed = [parse_prop(text) for text in cmd.prop]
            clip = label_clip(clip, [p for p, _ in parsed], {p.body_name: at for p, at in parsed if at is not None})
            report.derived.append(label_summary(clip))
        clip.save(cmd.out)
        print(json.dumps({"out": cmd.out, "duration_s": clip.duration, **asdict(report)}))
        return 0
    if isinstance(cmd, Deploy):
        return _deploy(cmd)
    if isinstance(cmd, EvalContact):
        from contactmimic.eval.contact_eval import evaluate_contact, save_results, write_report

        methods = {}
        for item in cmd.method:
            name, eq, paths = item.partition("=")
            if not eq or not name or not paths:
                raise ConfigError(f"eval-contact: --method takes NAME=CHECKPOINT[,CHECKPOINT...], got {item!r}.")
            missing = [p for p in paths.split(",") if not Path(p).is_file()]
            if missing:
                raise ConfigError(f"eval-contact: no checkpoint file {missing} for method {name!r}.")
            methods[name] = paths.split(",")
        results = evaluate_contact(methods, episodes=cmd.episodes, conditions=cmd.conditions,
                                   num_threads=cmd.num_threads, probes=cmd.probes,
                                   progress=lambda m: print(f"done {m}", file=sys.stderr))
        out = Path(cmd.out)
        save_results(results, out / "results.json")
        report = write_report(results, out)
        if cmd.video:
            from contactmimic.eval.contact_eval import render_on_off
            from contactmimic.video import RenderUnavailableError

            try:
                render_on_off(next(iter(methods.values()))[0], out / "on_off.mp4", num_threads=cmd.num_threads)
            except RenderUnavailableError as err:
                print(f"contactmimic: error: {err}", file=sys.stderr)
                return 3
        summary = {f"{r['method']} {r['condition']}": r["metrics"]["contact_bodies"]["mean"]
                   for r in results["results"]}
        print(json.dumps({"results": str(out / "results.json"), "report": str(report),
                          "contacts_made": summary}, indent=1))
        return 0
    if isinstance(cmd, MotionAuthor):
        from contactmimic.motion.library import MOTIONS, author_library

        if cmd.all == (cmd.name is not None):
            raise ConfigError(f"motion author: give one motion name or --all; motions: {list(MOTIONS)}.")
        names = list(MOTIONS) if cmd.all else [cmd.name]
        print(json.dumps(author_library(names, cmd.out, inflated=cmd.inflated), indent=1))
        return 0
    if isinstance(cmd, MotionView):
        from contactmimic.motion.clip import MotionClip
        from contactmimic.motion.view import render_clip
        from contactmimic.video import RenderUnavailableError

        try:
            frames = render_clip(MotionClip.load(cmd.clip), cmd.out, width=cmd.width, height=cmd.height)
        except RenderUnavailableError as err:
            print(f"contactmimic: error: {err}", file=sys.stderr)
            return 3
        print(json.dumps({"video": cmd.out, "frames": frames}))
        return 0
    if isinstance(cmd, Play):
        from contactmimic.eval.render import RenderUnavailableError, render_policy

        try:
            result = render_policy(cmd.checkpoint, cmd.object, cmd.out, damping=cmd.damping, stochastic=cmd.stochastic)
        except RenderUnavailableError as err:
            print(f"contactmimic: error: {err}", file=sys.stderr)
            return 3
        print(json.dumps({"video": str(result.video), "frames": result.frames, "final_opening": result.final_opening}))
        return 0
    if isinstance(cmd, DemoExport):
        from contactmimic.tasks.articulated import DEFAULT_OBJECTS
        from contactmimic.tasks.articulated.demo import export_demos

        print(json.dumps(export_demos(list(cmd.objects) or list(DEFAULT_OBJECTS), cmd.out)))
        return 0
    bench = cmd
    if bench.num_envs < 1 or bench.num_threads < 1 or bench.steps < 1 or bench.rounds < 1:
        raise ConfigError("bench sim: --num-envs, --num-threads, --steps and --rounds must all be >= 1.")
    registry.get_task(bench.task)  # fail fast on a bad task id
    from contactmimic.bench.sim import bench_sim

    result = bench_sim(task=bench.task, num_envs=bench.num_envs, num_threads=bench.num_threads,
                       steps=bench.steps, rounds=bench.rounds, mechanisms=bench.mechanisms, backend=bench.backend,
                       device=bench.device)
    if bench.json:
        print(json.dumps(result))
    else:
        print(f"{bench.task}: env {result['env_steps_per_s']:.0f} steps/s, raw {result['raw_steps_per_s']:.0f} "
              f"steps/s, ratio {result['ratio']:.3f}")
    return 0


def _deploy(cmd: Deploy) -> int:
    from contactmimic.deploy.sim2sim import Sim2Sim, render_on_off
    from contactmimic.motion.clip import MotionClip

    if (cmd.clip is None) == (cmd.motion is None):
        raise ConfigError("deploy: give the motion as --clip FILE.npz or --motion NAME (one of them).")
    if not Path(cmd.policy).is_file():
        raise ConfigError(f"deploy: no policy file {cmd.policy}.")
    if cmd.clip is not None:
        clip = MotionClip.load(cmd.clip)
    else:
        from contactmimic.motion.library import library_clip, motion_spec

        motion_spec(cmd.motion)  # a clear error for an unknown name
        clip = library_clip(cmd.motion)
    switches: dict[int, dict] = {}
    for item in cmd.switch:
        step, _, rest = item.partition(":")
        body, _, state = rest.partition("=")
        if not step.isdigit() or state not in ("on", "off", "clip"):
            raise ConfigError(f"deploy: --switch takes STEP:BODY=on|off|clip, got {item!r}.")
        switches.setdefault(int(step), {})[body] = {"on": True, "off": False, "clip": None}[state]
    runner = Sim2Sim.from_onnx(cmd.policy, clip)
    out = runner.run(cmd.steps or clip.num_frames - 1, switches=switches)
    summary = {"steps": len(out["pelvis_height"]), "final_pelvis_height": float(out["pelvis_height"][-1]),
               "min_pelvis_height": float(out["pelvis_height"].min()),
               "steps_in_contact": float(out["measured"].reshape(len(out["measured"]), -1).any(axis=1).mean())}
    if cmd.video:
        from contactmimic.video import RenderUnavailableError

        try:
            summary["video_frames"] = render_on_off(cmd.policy, clip, cmd.video, steps=cmd.steps)
            summary["video"] = cmd.video
        except RenderUnavailableError as err:
            print(f"contactmimic: error: {err}", file=sys.stderr)
            return 3
    print(json.dumps(summary))
    return 0


_ARGV: list[str] = []
"""The arguments of the running command (``train --gpus N`` re-runs them under torchrun)."""


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    global _ARGV
    _ARGV = sys.argv[1:] if argv is None else list(argv)
    try:
        return _run(_parse(_ARGV))
    except ConfigError as err:
        print(f"contactmimic: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
