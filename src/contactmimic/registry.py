"""Task ids -> (env config factory, training recipe). One record per task, as mjlab registers a
task's env and RL configs together; every lookup hands out a fresh config."""

from __future__ import annotations

import functools
import inspect
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from contactmimic.envs.config import EnvCfg
from contactmimic.envs.mixed import MixedEnvCfg, with_sim
from contactmimic.errors import ConfigError, check, unknown_name
from contactmimic.rl.configs import TrainCfg
from contactmimic.rl.recipes import hand_recipe, tracking_recipe


@dataclass(frozen=True)
class TaskRecord:
    task_id: str
    description: str
    env_cfg: Callable[..., EnvCfg | MixedEnvCfg]
    """Factory of a fresh env config (the default ``SimCfg``); accepts at least ``seed``."""
    recipe: Callable[[], TrainCfg] = hand_recipe
    """Factory of the task's training config (``rl.recipes``)."""


def _records() -> dict[str, TaskRecord]:
    from contactmimic.tasks.articulated import DEFAULT_OBJECTS, articulated_env_cfg, articulated_mixed_cfg
    from contactmimic.tasks.press import press_env_cfg

    records = [
        TaskRecord(
            "press", "2-link arm presses a pad on command (built-in test task; 1 contact body x 2 parts)", press_env_cfg
        ),
    ]
    for name, obj in DEFAULT_OBJECTS.items():
        description = f"51-DoF hand opens the {obj.kind} {name!r} from its grasp (DragMesh-2)"
        records.append(TaskRecord(f"open-{name}", description, functools.partial(articulated_env_cfg, object=name)))
    from contactmimic.motion.library.sitting import sitting_clip
    from contactmimic.tasks.humanoid.config import tracking_env_cfg

    records.append(
        TaskRecord(
            "sit-chair",
            "G1 tracks the built-in sitting clip onto a chair under its contact command (CONTACTMimic)",
            functools.partial(tracking_env_cfg, sitting_clip),
            tracking_recipe,
        )
    )
    records.append(
        TaskRecord(
            "open-all",
            "51-DoF hand opens all seven default objects, worlds split evenly among them",
            articulated_mixed_cfg,
        )
    )
    from contactmimic.motion.library import MOTIONS

    variants = {
        "": ({}, "under its contact command with the augmentations (CONTACTMimic)"),
        "-keypoint": ({"contact": False}, "without a contact command (the keypoint-only baseline)"),
        "-noaug": ({"augment": False}, "under its contact command, no augmentation (the ablation)"),
    }
    for name in MOTIONS:  # authored on first use (~10 s), cached per process
        for suffix, (overrides, text) in variants.items():
            records.append(
                TaskRecord(
                    f"motion-{name}{suffix}",
                    f"G1 tracks the library motion {name!r} {text}, paired with its inflated variant",
                    functools.partial(_library_motion_cfg, name, **overrides),
                    tracking_recipe,
                )
            )
    records += _motion_records()
    return {r.task_id: r for r in records}


def _library_motion_cfg(
    name: str,
    *,
    paired_on_feet: bool = False,
    balance_lead_s: float = 0.0,
    balance_margin: float | None = None,
    balance_from_s: float | None = None,
    lead_in_s: float = 0.0,
    stand_s: float | None = None,
    **kwargs,
):
    """The tracking task of library motion ``name`` paired with its inflated variant; ``paired_on_feet``
    pairs it with the variant balanced on the feet alone (``motion.authoring.author_inflated``);
    ``balance_lead_s`` > 0 authors both with their CoM planned that far ahead of each change of
    support (``motion.anticipation``), ``balance_margin`` m inside it (default
    ``authoring.BALANCE_MARGIN``), from ``balance_from_s`` s on (default: the whole clip).
    ``lead_in_s`` > 0 holds both clips' first frame that long before they move (``motion.lead_in``);
    ``stand_s`` replaces both by their first frame alone, held that long (a standing task)."""
    from contactmimic.motion.library import library_clip
    from contactmimic.tasks.humanoid.config import tracking_env_cfg

    check(
        not (lead_in_s and stand_s is not None),
        "lead_in_s and stand_s: give one (a standing clip has no motion to lead into).",
    )
    lead = {"balance_lead_s": balance_lead_s} if balance_lead_s else {}  # one cache entry for the default clip
    if balance_margin is not None:
        lead["balance_margin"] = balance_margin
    if balance_from_s is not None:
        lead["balance_from_s"] = balance_from_s
    original = functools.partial(library_clip, name, **lead)
    paired = functools.partial(library_clip, name, inflated=True, on_feet=paired_on_feet, **lead)
    if lead_in_s:
        from contactmimic.motion.lead_in import held_clip

        original, paired = (functools.partial(held_clip, clip, lead_in_s) for clip in (original, paired))
    if stand_s is not None:
        from contactmimic.motion.lead_in import stood_clip

        original, paired = (functools.partial(stood_clip, clip, stand_s) for clip in (original, paired))
    return tracking_env_cfg(original, paired=paired, **kwargs)


def _tracking_env_cfg():
    from contactmimic.tasks.humanoid.config import tracking_env_cfg

    return tracking_env_cfg


_library_motion_cfg.forwards_to = _tracking_env_cfg  # the override names a bad one's error lists


MOTIONS_ENV = "CONTACTMIMIC_MOTIONS"
"""Environment variable: motion sets to register, directories of clip files separated by ``os.pathsep``."""


def _motion_records() -> list[TaskRecord]:
    """``track-<clip>`` for every clip file (``*.npz``) of every motion set in ``$CONTACTMIMIC_MOTIONS``,
    and ``track-set-<directory>`` for each set (worlds split among its clips)."""
    from contactmimic.tasks.humanoid.config import tracking_env_cfg, tracking_set_cfg

    records = []
    for entry in filter(None, os.environ.get(MOTIONS_ENV, "").split(os.pathsep)):
        folder = Path(entry)
        if not folder.is_dir():
            raise ConfigError(f"{MOTIONS_ENV}: {folder} is not a directory of motion clips.")
        # a clip's inflated-geometry variant (NAME_inflated.npz) is its pair, not a motion of the set
        clips = [
            c
            for c in sorted(folder.glob("*.npz"))
            if not (c.stem.endswith("_inflated") and (folder / f"{c.stem[: -len('_inflated')]}.npz").is_file())
        ]
        for clip in clips:
            records.append(
                TaskRecord(
                    f"track-{clip.stem}",
                    f"G1 tracks the clip {clip} under its contact command",
                    functools.partial(tracking_env_cfg, clip),
                    tracking_recipe,
                )
            )
        if clips:
            records.append(
                TaskRecord(
                    f"track-set-{folder.name}",
                    f"G1 tracks the {len(clips)} clips of {folder}, worlds split evenly among them",
                    functools.partial(tracking_set_cfg, clips),
                    tracking_recipe,
                )
            )
    return records


def task_ids() -> list[str]:
    return list(_records())


def get_task(task_id: str) -> TaskRecord:
    records = _records()
    if task_id not in records:
        raise unknown_name("task id", task_id, records)
    return records[task_id]


def _override_names(factory: Callable) -> set[str]:
    """The keyword names ``factory`` takes: its own, and where it passes ``**kwargs`` on, those of the
    config function it names in a ``forwards_to`` attribute (a zero-argument callable returning it)."""
    params = inspect.signature(factory).parameters.values()
    names = {p.name for p in params if p.kind is not inspect.Parameter.VAR_KEYWORD}
    func = getattr(factory, "func", factory)  # a functools.partial's function
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params) and hasattr(func, "forwards_to"):
        names |= _override_names(func.forwards_to())
    return names


def parse_overrides(items: tuple[str, ...] | list[str], *, flag: str) -> dict:
    """``KEY=VALUE`` task overrides as a dict, values parsed as JSON where they are JSON (``true``,
    ``0.3``, ``["torso_link"]``), else kept as strings."""
    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ConfigError(f"{flag} takes KEY=VALUE, got {item!r}.")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def make_env_cfg(
    task_id: str,
    *,
    num_envs: int | None = None,
    num_threads: int | None = None,
    backend: str | None = None,
    device: str | None = None,
    **overrides,
) -> EnvCfg | MixedEnvCfg:
    """A fresh env config of ``task_id``: the factory builds the task with its keyword ``overrides``
    (e.g. ``seed``, ``objects``), then the sim settings given here (None: the task's default) are
    applied once, through ``envs.mixed.with_sim`` (a mixed task's worlds are re-split)."""
    factory = get_task(task_id).env_cfg
    try:
        cfg = factory(**overrides)
    except TypeError as err:  # an override the factory does not take
        names = sorted(n for n in _override_names(factory) if n not in ("clip", "clips"))
        unknown = sorted(set(overrides) - set(names)) or sorted(overrides)
        raise ConfigError(f"task {task_id!r} does not take the overrides {unknown}; its config takes {names}.") from err
    return with_sim(cfg, num_envs=num_envs, num_threads=num_threads, backend=backend, device=device)
