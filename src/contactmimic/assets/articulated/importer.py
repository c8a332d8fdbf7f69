"""Import an articulated object from whatever the user has: an MJCF file or a GAPartNet /
PartNet-Mobility folder, picked by what the path is (the CLI's ``object import``)."""

from __future__ import annotations

from pathlib import Path

from contactmimic.assets.articulated.mjcf import import_mjcf
from contactmimic.assets.articulated.urdf import import_partnet
from contactmimic.errors import ConfigError


def import_object(
    path: str | Path, *, joint: str | None, handle: str, out: str | Path, cache: str | None = None
) -> dict:
    """Import an MJCF file or a GAPartNet / PartNet-Mobility folder (picked by what ``path`` is)."""
    path = Path(path)
    if path.is_dir():
        return import_partnet(path, joint=joint, handle=handle, out=out, cache=cache)
    if path.suffix.lower() == ".xml" or path.is_file():
        return import_mjcf(path, joint=joint, handle=handle, out=out)
    raise ConfigError(f"object import: {path} is neither an MJCF file nor a GAPartNet / PartNet-Mobility folder.")
