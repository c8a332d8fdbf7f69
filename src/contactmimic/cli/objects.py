"""CLI commands about tasks and the hand task's objects: list, render, object import, demo export."""

from __future__ import annotations

import json
from dataclasses import dataclass

import tyro


@dataclass(frozen=True)
class ListTasks:
    """List the registered task ids."""


def run_list(cmd: ListTasks, ctx) -> int:
    from contactmimic import registry

    for task_id in registry.task_ids():
        print(f"{task_id}\t{registry.get_task(task_id).description}")
    return 0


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


def run_render(cmd: Render, ctx) -> int:
    from contactmimic.eval.render import render_demo

    result = render_demo(cmd.object, cmd.out, width=cmd.width, height=cmd.height, fps=cmd.fps, still=cmd.still)
    print(
        json.dumps(
            {
                "video": str(result.video),
                "frames": result.frames,
                "final_opening": result.final_opening,
                "still": None if result.still is None else str(result.still),
            }
        )
    )
    return 0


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


def run_object_import(cmd: ObjectImport, ctx) -> int:
    from contactmimic.assets.articulated.importer import import_object

    print(json.dumps(import_object(cmd.path, joint=cmd.joint, handle=cmd.handle, out=cmd.out, cache=cmd.cache)))
    return 0


@dataclass(frozen=True)
class DemoExport:
    """Export the pure-geometry opening demos (hand qpos, part angle, handle pose per frame)."""

    out: str
    """Directory for <object>.npz files and index.json."""
    objects: tuple[str, ...] = ()
    """Default object names or imported directories (default: the seven default objects)."""


def run_demo_export(cmd: DemoExport, ctx) -> int:
    from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS
    from contactmimic.tasks.articulated.demo import export_demos

    print(json.dumps(export_demos(list(cmd.objects) or list(DEFAULT_OBJECTS), cmd.out)))
    return 0
