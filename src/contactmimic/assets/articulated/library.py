"""Where task objects come from: a default procedural instance by name, or a directory written by
``contactmimic object import`` (``object.xml`` + ``object.json``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco

from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS, HandleBox, ObjectInfo, get_object, object_spec
from contactmimic.errors import ConfigError

OBJECT_XML = "object.xml"
OBJECT_JSON = "object.json"
FORMAT_VERSION = 1


def info_to_json(info: ObjectInfo) -> dict:
    return {"format_version": FORMAT_VERSION, **dataclasses.asdict(info)}


def info_from_json(data: dict, path: Path) -> ObjectInfo:
    if data.get("format_version") != FORMAT_VERSION:
        raise ConfigError(
            f"{path}: object format_version {data.get('format_version')!r} is not {FORMAT_VERSION}; "
            "re-import the object."
        )
    data = {k: v for k, v in data.items() if k != "format_version"}
    box = data.pop("handle_box", None)
    for key in ("part_geoms", "handle_geoms", "body_geoms", "range"):
        data[key] = tuple(data[key])
    return ObjectInfo(**data, handle_box=HandleBox(**{k: tuple(v) for k, v in box.items()}) if box else None)


def load_object_dir(path: str | Path) -> tuple[mujoco.MjSpec, ObjectInfo]:
    """An imported object: its MJCF and its annotation."""
    path = Path(path)
    xml, meta = path / OBJECT_XML, path / OBJECT_JSON
    for f in (xml, meta):
        if not f.is_file():
            raise ConfigError(
                f"{path} is not an imported object: {f.name} is missing (write one with `contactmimic object import`)."
            )
    info = info_from_json(json.loads(meta.read_text()), meta)
    return mujoco.MjSpec.from_file(str(xml)), info


def resolve_object(name_or_dir: str) -> tuple[str, mujoco.MjSpec, ObjectInfo]:
    """(cache key, spec, info) of a default object name or an imported object directory."""
    if name_or_dir in DEFAULT_OBJECTS:
        spec, info = object_spec(get_object(name_or_dir))
        return name_or_dir, spec, info
    path = Path(name_or_dir)
    if path.is_dir():
        spec, info = load_object_dir(path)
        digest = (path / OBJECT_JSON).stat().st_mtime_ns, (path / OBJECT_XML).stat().st_mtime_ns
        return f"{path.resolve()}@{digest}", spec, info
    get_object(name_or_dir)  # raises, listing the default names
    raise AssertionError("unreachable")
