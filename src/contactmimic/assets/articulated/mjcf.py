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


def _mesh_assets(spec: mujoco.MjSpec, source_dir: Path) -> dict[str, bytes]:
    """Mesh files the MJCF references, to copy next to the imported object (under ``meshes/``)."""
    assets = {}
    meshdir = source_dir / (spec.meshdir or "")
    for mesh in spec.meshes:
        if mesh.file:
            src = meshdir / mesh.file
            if not src.is_file():
                raise ConfigError(f"object import: mesh file {src} referenced by mesh {mesh.name!r} is missing.")
            assets[f"meshes/{Path(mesh.file).name}"] = src.read_bytes()
            mesh.file = Path(mesh.file).name
    spec.meshdir = "meshes"
    return assets


def import_mjcf(path: str | Path, *, joint: str | None, handle: str, out: str | Path, **dynamics) -> dict:
    """Import a standalone MJCF articulated object; returns the summary the CLI prints."""
    path = Path(path)
    spec = _load_mjcf(path)
    assets = _mesh_assets(spec, path.parent)
    spec, info, summary = prepare_object(spec, name=Path(out).name, joint=joint, handle=handle, **dynamics)
    summary["out"] = str(write_object(spec, info, out, assets))
    summary["source"] = "mjcf"
    return summary
