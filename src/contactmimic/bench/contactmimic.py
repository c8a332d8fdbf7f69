"""The CONTACTMimic sweep: train CONTACTMimic, its keypoint-only baseline and its no-augmentation
ablation on one library motion over several seeds, then run the contact-controllability protocol
(``eval.contact_eval``) on every variant; one results JSON and one report.

Jobs (one training per variant and seed, then one evaluation per variant over all its seeds and the
four conditions) run in local processes or on Ray (``bench.jobs``). Each writes its output
atomically to a fixed place under ``out`` and is skipped when that output exists, so a rerun of the
same command continues an interrupted sweep; a training resumes from its last checkpoint. The
evaluation runs on each training's last checkpoint exported to ONNX (``out/policies/``), the files
a results folder keeps, so its tables are reproducible from what it holds.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from contactmimic.bench.jobs import JobsCfg, check_executor, run_jobs
from contactmimic.errors import ConfigError, check, unknown_name

VARIANTS = {"contactmimic": "", "keypoint": "-keypoint", "noaug": "-noaug"}
"""Variant name -> suffix of its ``motion-<name>`` task id."""


@dataclass(frozen=True)
class ContactMimicCfg:
    """Train CONTACTMimic, the keypoint-only baseline and the no-augmentation ablation on one library
    motion over seeds, then run the contact-controllability protocol on each; results.json + report.md.
    Re-running the same command continues an interrupted sweep."""

    motion: str = "sit_and_squat"
    variants: tuple[str, ...] = tuple(VARIANTS)
    method: str = "state_only"
    seeds: tuple[int, ...] = (0, 1, 2)
    seeds_by_variant: tuple[str, ...] = ()
    """``VARIANT=S,S,...`` entries that give a variant other seeds than ``seeds`` (e.g.
    ``contactmimic=0,1,2 keypoint=0``): a study grows unevenly, CONTACTMimic's seeds first and the
    baselines' one seed each, and its results folder still holds every variant."""
    iterations: int = 400
    num_envs: int = 64
    num_steps_per_env: int = 24
    init_std: float | None = None
    """The learned std's start (None: the recipe's; the studies before 2026-12-19 trained with 1.0)."""
    episodes: int = 16
    start: str = "kicked"
    """The evaluation's start (``tasks.humanoid.config.START_NOISE``): kicked (training's root noise; its
    results in OUT) or still (mjlab's play mode; its results in OUT/still, the same trainings)."""
    probes: bool = False
    deployable: bool = False
    """Train every variant with ``state_estimation=False`` (the actor on IMU and encoders only), so its
    policies run in ``deploy`` and ``sim2sim``; the ten-motion study's setting."""
    symmetry: bool = False
    """Train every variant with PPO's mirror augmentation (``TrainCfg.symmetry``: each minibatch also holds
    its transitions' left-right mirrors)."""
    mirror_loss: float = 0.0
    """With ``symmetry``: the mirror loss's weight (``TrainCfg.mirror_loss``)."""
    learning_epochs: int | None = None
    """PPO's passes over each rollout (``TrainCfg.num_learning_epochs``; None: the recipe's, 5). At 256 worlds with
    the mirror the update is over half of an iteration's wall time (docs/benchmarks.md), so this is the lever on
    env steps per second that the physics is not."""
    set: tuple[str, ...] = ()
    """Task overrides KEY=VALUE (JSON values) for every variant's training, as ``train --set``
    (e.g. ``action_saturation=true``); the policies carry them, so the evaluation replays them."""
    out: str = "runs/contactmimic"
    workers: int = 0
    """Parallel local jobs (0: the core count)."""
    executor: str = "local"
    """'local' processes or 'ray' tasks (the [ray] extra; --ray-address to join a cluster)."""
    ray_address: str | None = None
    restore_from: str | None = None
    """A committed results folder of this study (its ``results.json`` and ``policies/``): its
    evaluations, probes and policies are put back under ``out`` first (``restore``), so a study
    continued on another machine trains and evaluates only what the folder lacks."""

    def __post_init__(self) -> None:
        from contactmimic.motion.library import MOTIONS

        if self.motion not in MOTIONS:
            raise unknown_name("library motion", self.motion, MOTIONS)
        for v in self.variants:
            if v not in VARIANTS:
                raise unknown_name("variant", v, VARIANTS)
        check_executor(self.executor)
        self._seeds_by_variant()  # a bad entry fails here, in one line, not in a worker
        from contactmimic.tasks.humanoid.config import START_NOISE

        if self.start not in START_NOISE:
            raise unknown_name("start", self.start, START_NOISE)
        overrides = self.task_overrides()
        if overrides:  # a bad name or value in one line now, not in every worker after minutes
            from contactmimic.registry import make_env_cfg

            for suffix in {VARIANTS[v] for v in self.variants}:
                make_env_cfg(f"motion-{self.motion}{suffix}", **overrides)
        check(
            self.iterations >= 1 and self.episodes >= 1 and self.num_envs >= 1 and len(self.seeds) >= 1,
            "iterations, episodes, num_envs and seeds must be positive.",
        )

    def seeds_of(self, variant: str) -> tuple[int, ...]:
        """The seeds ``variant`` trains and is evaluated over: its ``seeds_by_variant`` entry, else ``seeds``."""
        return self._seeds_by_variant().get(variant, self.seeds)

    def _seeds_by_variant(self) -> dict[str, tuple[int, ...]]:
        given = {}
        for entry in self.seeds_by_variant:
            name, sep, seeds = entry.partition("=")
            check(
                sep == "=" and name in self.variants,
                f"--seeds-by-variant: {entry!r} is not VARIANT=S,S,... with VARIANT one of {list(self.variants)}.",
            )
            try:
                given[name] = tuple(int(x) for x in seeds.split(","))
            except ValueError:
                raise ConfigError(f"--seeds-by-variant: {entry!r}: seeds are integers separated by commas.") from None
        return given

    def task_overrides(self) -> dict:
        """The trainings' task overrides: ``--deployable``'s, then ``--set``'s."""
        from contactmimic.registry import parse_overrides

        return ({"state_estimation": False} if self.deployable else {}) | parse_overrides(
            self.set, flag="bench contactmimic: --set"
        )


def _run_dir(cfg: ContactMimicCfg, variant: str, seed: int) -> Path:
    return Path(cfg.out) / "train" / f"{variant}_s{seed}"


def _eval_path(cfg: ContactMimicCfg, variant: str) -> Path:
    """The evaluation of ``variant``'s checkpoints of ``cfg.seeds`` after ``cfg.iterations``: a rerun with
    more iterations or more seeds (a study grown one seed at a time) continues the trainings and
    evaluates them again, rather than reading an evaluation of fewer seeds."""
    suffix = "" if cfg.start == "kicked" else f"_{cfg.start}"
    seeds = "-".join(str(s) for s in cfg.seeds_of(variant))
    return Path(cfg.out) / "eval" / f"{variant}_it{cfg.iterations}_s{seeds}{suffix}.json"


def training_of(cfg: ContactMimicCfg, variant: str, seed: int):
    """The task id and ``TrainCfg`` one of the sweep's trainings runs: the task's recipe with the sweep's
    settings on it."""
    from dataclasses import replace

    from contactmimic.registry import get_task

    task = f"motion-{cfg.motion}{VARIANTS[variant]}"
    tcfg = replace(
        get_task(task).recipe(),
        method=cfg.method,
        iterations=cfg.iterations,
        num_steps_per_env=cfg.num_steps_per_env,
        seed=seed,
        save_interval=max(1, min(50, cfg.iterations // 4)),
    )  # a killed job loses <= 50 iterations
    if cfg.init_std is not None:
        tcfg = replace(tcfg, init_std=cfg.init_std)
    tcfg = replace(tcfg, symmetry=cfg.symmetry, mirror_loss=cfg.mirror_loss)
    if cfg.learning_epochs is not None:
        tcfg = replace(tcfg, num_learning_epochs=cfg.learning_epochs)
    return task, tcfg


def _train_job(cfg_dict: dict, variant: str, seed: int) -> str:
    import contextlib
    import io

    from contactmimic.runs.train import train

    cfg = ContactMimicCfg(**cfg_dict)
    task, tcfg = training_of(cfg, variant, seed)
    overrides = cfg.task_overrides() or None
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints a block per iteration
        train(
            task,
            tcfg,
            num_envs=cfg.num_envs,
            num_threads=1,
            run_dir=_run_dir(cfg, variant, seed),
            task_overrides=overrides,
        )
    return f"train {variant} s{seed}"


def policy_path(cfg: ContactMimicCfg, variant: str, seed: int) -> Path:
    """The exported policy (ONNX, about 1 MB) of a training's last checkpoint: the file the sweep
    evaluates, so a results folder that keeps ``policies/`` holds exactly the policies its tables
    scored, and ``eval-contact`` on them reproduces it (the evaluation is seeded)."""
    return Path(cfg.out) / "policies" / f"{variant}_s{seed}_it{cfg.iterations}.onnx"


def _probes_path(cfg: ContactMimicCfg, variant: str) -> Path:
    """The linear probes of ``variant``'s actors, beside its evaluation (``_eval_path``)."""
    path = _eval_path(cfg, variant)
    return path.with_name(f"{path.stem}_probes.json")


def _eval_job(cfg_dict: dict, variant: str) -> str:
    """Export each seed's last checkpoint and run the protocol on the ONNX files; with ``probes``, the
    same rollouts also give the linear probes (``_probes_path``), read from those files' layers."""
    from contactmimic.eval.contact_eval import evaluate_contact, save_results
    from contactmimic.rl.runner import latest_checkpoint
    from contactmimic.runs.export import export_onnx

    cfg = ContactMimicCfg(**cfg_dict)
    policies = []
    # a policy on disk is that training's last checkpoint already (restored, or exported)
    for s in cfg.seeds_of(variant):
        path = policy_path(cfg, variant, s)
        if not path.is_file():
            export_onnx(latest_checkpoint(_run_dir(cfg, variant, s)), path)
        policies.append(str(path))
    results = evaluate_contact(
        {variant: policies}, episodes=cfg.episodes, num_threads=1, start=cfg.start, probes=cfg.probes
    )
    if cfg.probes:
        save_results({"policies": policies, "probes": results["probes"]}, _probes_path(cfg, variant))
    save_results(results | {"probes": {}}, _eval_path(cfg, variant))
    return f"eval {variant}"


def _probes_job(cfg_dict: dict, variant: str) -> str:
    """The probes of an evaluation made without them: the protocol again on the same ONNX files (the
    evaluation is seeded, so the rollouts are those its tables scored), keeping only the probes. It
    needs no training run on disk, only ``policies/``, so a results folder's shipped files can be probed."""
    from contactmimic.eval.contact_eval import evaluate_contact, save_results

    cfg = ContactMimicCfg(**cfg_dict)
    policies = [str(policy_path(cfg, variant, s)) for s in cfg.seeds_of(variant)]
    results = evaluate_contact({variant: policies}, episodes=cfg.episodes, num_threads=1, probes=True, start=cfg.start)
    save_results({"policies": policies, "probes": results["probes"]}, _probes_path(cfg, variant))
    return f"probes {variant}"


def merge(parts: list[dict]) -> dict:
    """One results dict from per-variant evaluations (their methods, tasks, results and probes)."""
    merged = dict(parts[0])
    for key in ("tasks", "methods", "probes"):
        merged[key] = {k: v for p in parts for k, v in p[key].items()}
    merged["results"] = [r for p in parts for r in p["results"]]
    return merged


def _needs_training(cfg: ContactMimicCfg, variant: str, seed: int) -> bool:
    """A training is done when its run reached ``cfg.iterations``, or when its exported policy is on
    disk (``policy_path``: written only from a finished run's last checkpoint): a study continued on
    another machine from a committed results folder (``restore``) trains only what it lacks."""
    from contactmimic.rl.runner import finished

    return not (finished(_run_dir(cfg, variant, seed), cfg.iterations) or policy_path(cfg, variant, seed).is_file())


def _copy_missing(source: Path, target: Path) -> bool:
    """Copy ``source`` to ``target`` atomically unless ``target`` exists; whether it copied."""
    import shutil

    from contactmimic.atomic import replacing

    if target.is_file():
        return False
    target.parent.mkdir(parents=True, exist_ok=True)
    with replacing(target) as tmp:
        shutil.copyfile(source, tmp)
    return True


def restore(cfg: ContactMimicCfg, folder: str | Path) -> list[str]:
    """Put a results folder's per-variant evaluations, probes and ONNX policies back under
    ``cfg.out`` where they are missing (what a sweep's own jobs would have written there), and the
    policies of finished seeds that no evaluation covers yet (a study committed seed by seed: such a
    seed is then not trained again); returns the variants and ``<variant>_s<seed>`` restored. The
    folder must be of the same motion, iterations and start."""
    import re
    from dataclasses import replace

    from contactmimic.errors import ConfigError
    from contactmimic.eval.contact_eval import load_results, save_results

    folder = Path(folder)
    check(
        (folder / "results.json").is_file(),
        f"--restore-from {folder}: no results.json there (a results folder of "
        "`bench contactmimic` holds results.json and policies/).",
    )
    results = load_results(folder / "results.json")
    sweep = results.get("sweep") or {}
    for key in ("motion", "iterations", "start"):
        if sweep.get(key) != getattr(cfg, key):
            raise ConfigError(
                f"{folder}/results.json is a study with {key}={sweep.get(key)!r}, this sweep has "
                f"{getattr(cfg, key)!r}: restore from a folder of the same study."
            )
    for key, default in (("symmetry", False), ("mirror_loss", 0.0), ("learning_epochs", None)):
        if sweep.get(key, default) != getattr(cfg, key):
            raise ConfigError(
                f"{folder}/results.json is a study with {key}={sweep.get(key, default)}, this sweep "
                f"has {getattr(cfg, key)}: restore from a folder of the same study."
            )
    theirs = replace(cfg, deployable=bool(sweep.get("deployable", False)), set=tuple(sweep.get("set", ())))
    if theirs.task_overrides() != cfg.task_overrides():
        raise ConfigError(
            f"{folder}/results.json is a study trained with the task overrides "
            f"{theirs.task_overrides()}, this sweep has {cfg.task_overrides()}: restore from a "
            "folder of the same study."
        )
    restored = []
    for variant, policies in results["methods"].items():
        names = [Path(p).name for p in policies]
        seeds = tuple(int(m[1]) for m in (re.search(r"_s(\d+)_it\d+\.onnx$", n) for n in names) if m)
        check(len(seeds) == len(names), f"{folder}: policy names {names} are not <variant>_s<seed>_it<N>.onnx.")
        vcfg = replace(cfg, seeds=seeds, seeds_by_variant=())
        if _eval_path(vcfg, variant).is_file():
            continue
        targets = [policy_path(vcfg, variant, s) for s in seeds]
        for name, target in zip(names, targets, strict=True):
            source = folder / "policies" / name
            check(source.is_file(), f"{folder}: {source} is missing; a results folder keeps the policies it scored.")
            _copy_missing(source, target)
        paths = [str(t) for t in targets]
        part = {k: v for k, v in results.items() if k != "sweep"} | {
            "tasks": {variant: results["tasks"][variant]},
            "methods": {variant: paths},
            "results": [r for r in results["results"] if r["method"] == variant],
            "probes": {},
        }
        if (results.get("probes") or {}).get(variant):
            save_results(
                {"policies": paths, "probes": {variant: results["probes"][variant]}}, _probes_path(vcfg, variant)
            )
        save_results(part, _eval_path(vcfg, variant))
        restored.append(variant)
    for source in sorted((folder / "policies").glob("*.onnx")):  # finished seeds not yet in an evaluation
        named = re.fullmatch(r"([a-z]+)_s(\d+)_it(\d+)\.onnx", source.name)
        if not named or named[1] not in cfg.variants or int(named[3]) != cfg.iterations:
            continue
        target = policy_path(cfg, named[1], int(named[2]))
        if _copy_missing(source, target):
            restored.append(f"{named[1]}_s{named[2]}")
    return restored


def run_contactmimic(cfg: ContactMimicCfg) -> dict:
    """Run (or continue) the sweep; returns the paths it wrote."""
    from contactmimic.eval.contact_eval import save_results, write_report

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.restore_from:
        restore(cfg, cfg.restore_from)
    jobs = JobsCfg(executor=cfg.executor, workers=cfg.workers or os.cpu_count() or 1, ray_address=cfg.ray_address)
    cfg_dict = asdict(cfg)
    run_jobs(
        [(_train_job, cfg_dict, v, s) for v in cfg.variants for s in cfg.seeds_of(v) if _needs_training(cfg, v, s)],
        jobs,
        "train",
    )
    run_jobs([(_eval_job, cfg_dict, v) for v in cfg.variants if not _eval_path(cfg, v).is_file()], jobs, "eval")
    if cfg.probes:
        run_jobs(
            [(_probes_job, cfg_dict, v) for v in cfg.variants if not _probes_path(cfg, v).is_file()], jobs, "probes"
        )
    parts = []
    for v in cfg.variants:
        part = json.loads(_eval_path(cfg, v).read_text())
        if _probes_path(cfg, v).is_file():  # probes made by this sweep or an earlier one with --probes
            part["probes"] = json.loads(_probes_path(cfg, v).read_text())["probes"]
        parts.append(part)
    report_dir = out if cfg.start == "kicked" else out / cfg.start
    results = save_results(merge(parts) | {"sweep": cfg_dict}, report_dir / "results.json")
    report = write_report(json.loads(results.read_text()), report_dir)
    return {"results": str(results), "report": str(report)}
