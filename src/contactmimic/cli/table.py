"""The command table: subcommand words -> (the dataclass tyro parses the flags into, its handler).

A handler is ``f(cfg, ctx) -> exit code``; it prints its result (JSON where a tool may read it) and
raises ``ConfigError`` for bad input, which ``cli.main`` turns into one line and exit code 2.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from contactmimic.bench.contactmimic import ContactMimicCfg
from contactmimic.cli import bench, datasets, deploy, learning, motion, objects, play


@dataclass(frozen=True)
class Context:
    """What a handler may need beyond its config."""

    argv: tuple[str, ...]
    """The command line after ``contactmimic`` (``train --gpus N`` re-runs it under torchrun; sweeps
    record it in their reports)."""


@dataclass(frozen=True)
class Command:
    cfg: type
    handler: Callable[..., int]
    default: Callable[[list[str]], Any] | None = None
    """The defaults from the command's first words (``train TASK`` starts from the task's recipe)."""


COMMANDS: dict[tuple[str, ...], Command] = {
    ("list",): Command(objects.ListTasks, objects.run_list),
    ("train",): Command(learning.Train, learning.run_train, learning.train_defaults),
    ("eval",): Command(learning.Eval, learning.run_eval),
    ("export",): Command(learning.Export, learning.run_export),
    ("play",): Command(play.Play, play.run_play),
    ("policies",): Command(play.Policies, play.run_policies),
    ("eval-contact",): Command(learning.EvalContact, learning.run_eval_contact),
    ("bench", "sim"): Command(bench.BenchSim, bench.run_bench_sim),
    ("bench", "train"): Command(learning.BenchTrain, learning.run_bench_train),
    ("bench", "dragmesh"): Command(bench.BenchDragmesh, bench.run_bench_dragmesh),
    ("bench", "contactmimic"): Command(ContactMimicCfg, bench.run_bench_contactmimic),
    ("bench", "dataset"): Command(bench.BenchDataset, bench.run_bench_dataset),
    ("bench", "ten"): Command(bench.BenchTen, bench.run_bench_ten),
    ("bench", "act"): Command(bench.BenchAct, bench.run_bench_act),
    ("render",): Command(objects.Render, objects.run_render),
    ("object", "import"): Command(objects.ObjectImport, objects.run_object_import),
    ("demo", "export"): Command(objects.DemoExport, objects.run_demo_export),
    ("motion", "import"): Command(motion.MotionImport, motion.run_motion_import),
    ("motion", "author"): Command(motion.MotionAuthor, motion.run_motion_author),
    ("motion", "view"): Command(motion.MotionView, motion.run_motion_view),
    ("deploy",): Command(deploy.Deploy, deploy.run_deploy),
    ("sim2sim",): Command(deploy.Sim2SimTrials, deploy.run_sim2sim),
    ("dataset", "synth"): Command(datasets.DatasetSynth, datasets.run_dataset_synth),
    ("dataset", "validate"): Command(datasets.DatasetValidate, datasets.run_dataset_validate),
    ("dataset", "view"): Command(datasets.DatasetView, datasets.run_dataset_view),
}
