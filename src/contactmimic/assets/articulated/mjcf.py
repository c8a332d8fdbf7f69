"""Import a standalone MJCF articulated object: load it, gather the mesh files it references, then
the shared normalization (``normalize.prepare_object``) and the atomic write."""

from __future__ import annotations

from pathlib import Path

import mujoco

from contactmimic.assets.articulated.normalize import prepare_object, write_object
from contactmimic.errors import ConfigError


def _load_mjcf(path: Path) -> mujoco.MjSpec:
    if not path.is_file():
        raise ConfigError(f"object import: no such file {path}.")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as err:  # MuJoCo's parser raises ValueError with its own message
        raise ConfigError(f"object import: {path} is not a valid MJCF file: {err}") from err


_KINDS = {"meshes": "meshdir", "textures": "texturedir", "hfields": "assetdir", "skins": "assetdir"}
"""Spec element lists with a ``file`` -> the compiler directory their relative paths start from."""


def _file_assets(spec: mujoco.MjSpec, source_dir: Path) -> tuple[dict[str, bytes], dict[str, str]]:
    """Every file the MJCF references (meshes, textures, height fields, skins), resolved against the
    source file's folder and its ``<compiler>`` directories (``<include>`` files are already
    merged by MuJoCo's parser). The spec's paths are made absolute so it compiles from anywhere;
    returns the files' bytes by their place in the output folder (``<kind>/<name>``) and the map
    absolute path -> that place, which ``write_object`` writes into the XML."""
    assets: dict[str, bytes] = {}
    places: dict[str, str] = {}
    for kind, directory in _KINDS.items():
        base = source_dir / (getattr(spec.compiler, directory, "") or getattr(spec, directory, "") or "")
        for element in getattr(spec, kind, []):
            if not element.file:
                continue
            src = Path(element.file) if Path(element.file).is_absolute() else base / element.file
            src = src.resolve()
            if not src.is_file():
                raise ConfigError(f"object import: {kind[:-1]} file {src} (referenced by {element.name!r}) is missing.")
            if str(src) not in places:
                name, k = src.name, 1
                while f"{kind}/{name}" in assets:  # two files of one name from different folders
                    name, k = f"{src.stem}_{k}{src.suffix}", k + 1
                places[str(src)] = f"{kind}/{name}"
                assets[places[str(src)]] = src.read_bytes()
            element.file = str(src)
    for directory in set(_KINDS.values()):
        for owner in (spec.compiler, spec):
            if hasattr(owner, directory):
                setattr(owner, directory, "")
    return assets, places


def import_mjcf(path: str | Path, *, joint: str | None, handle: str, out: str | Path, **dynamics) -> dict:
    """Import a standalone MJCF articulated object; returns the summary the CLI prints. The output
    folder is self-contained: every asset is copied into it, and it loads from anywhere."""
    path = Path(path)
    spec = _load_mjcf(path)
    assets, places = _file_assets(spec, path.parent)
    spec, info, summary = prepare_object(spec, name=Path(out).name, joint=joint, handle=handle, **dynamics)
    summary["out"] = str(write_object(spec, info, out, assets, places))
    summary["source"] = "mjcf"
    summary["assets"] = sorted(assets)
    return summary
