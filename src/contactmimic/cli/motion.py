"""CLI commands about motion clips: motion import, author, view."""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import asdict, dataclass

import tyro

from contactmimic.errors import ConfigError

log = logging.getLogger(__name__)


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
    file carries that object's poses (name = kind unless name=... is given). A prop the file places
    has its frame at its centre (origin=center, as mocap records objects); one placed with @x,y,z at
    its bottom (origin=bottom); origin=... overrides either."""


def run_motion_import(cmd: MotionImport, ctx) -> int:
    from contactmimic.assets.g1.robot import g1_spec
    from contactmimic.motion.humoto import import_humoto, is_humoto
    from contactmimic.motion.importers import import_motion
    from contactmimic.motion.kinematics import Robot
    from contactmimic.motion.scene import label_clip, label_summary, parse_prop

    if not cmd.out.endswith(".npz"):
        raise ConfigError(f"motion import: --out must be an .npz file, got {cmd.out}.")
    parsed = [parse_prop(text) for text in cmd.prop]
    if is_humoto(cmd.path):
        clip = import_humoto(cmd.path, {p.body_name: p for p, _ in parsed})
        clip.save(cmd.out)
        print(
            json.dumps(
                {
                    "out": cmd.out,
                    "duration_s": clip.duration,
                    "format": "humoto",
                    "derived": [label_summary(clip)],
                    "balance": _balance_warning(clip, cmd.out),
                }
            )
        )
        return 0
    # a prop the file places is a mocap object: its pose is its centre unless told otherwise (a HUMOTO
    # sequence above places its own props by its own convention)
    parsed = [
        (dataclasses.replace(p, origin="center") if at is None and "origin=" not in text else p, at)
        for (p, at), text in zip(parsed, cmd.prop, strict=True)
    ]
    clip, report = import_motion(cmd.path, Robot.from_model(g1_spec().compile()))
    if parsed:
        clip = label_clip(clip, [p for p, _ in parsed], {p.body_name: at for p, at in parsed if at is not None})
        report.derived.append(label_summary(clip))
    clip.save(cmd.out)
    print(
        json.dumps(
            {"out": cmd.out, "duration_s": clip.duration, **asdict(report), "balance": _balance_warning(clip, cmd.out)}
        )
    )
    return 0


def _balance_warning(clip, out: str) -> dict:
    """The balance check of an imported clip, as a warning only: a library motion that fails it is
    re-authored, but an imported clip is the user's data (a dynamic motion may rightly leave the
    quasi-static support for a while)."""
    from contactmimic.motion.balance import MAX_OUTSIDE_S, check_balance

    check = check_balance(clip)
    if not check.passed:
        log.warning(
            "motion import: %s may not be one a body can perform: its CoM is up to %.0f cm outside the "
            "support for %.2f s at a stretch (library motions must stay within %.1f s; motion.balance)",
            out,
            100 * check.max_outside_m,
            check.longest_outside_s,
            MAX_OUTSIDE_S,
        )
    return check.as_dict()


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


def run_motion_author(cmd: MotionAuthor, ctx) -> int:
    from contactmimic.motion.library import MOTIONS, author_library

    if cmd.all == (cmd.name is not None):
        raise ConfigError(f"motion author: give one motion name or --all; motions: {list(MOTIONS)}.")
    names = list(MOTIONS) if cmd.all else [cmd.name]
    print(json.dumps(author_library(names, cmd.out, inflated=cmd.inflated), indent=1))
    return 0


@dataclass(frozen=True)
class MotionView:
    """Render a clip (.npz) to mp4, contact bodies drawn red while their label is on."""

    clip: tyro.conf.Positional[str]
    out: str = "motion.mp4"
    width: int = 640
    height: int = 480


def run_motion_view(cmd: MotionView, ctx) -> int:
    from contactmimic.motion.clip import MotionClip
    from contactmimic.motion.view import render_clip

    frames = render_clip(MotionClip.load(cmd.clip), cmd.out, width=cmd.width, height=cmd.height)
    print(json.dumps({"video": cmd.out, "frames": frames}))
    return 0
