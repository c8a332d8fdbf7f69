"""A disk cache of the library's authored clips, so a process does not solve the same IK again.

Authoring one library motion (``motion.authoring.author``: a bounded mink QP per frame) takes 4-8 s
on one core (``scripts/bench_clip_cache.py``), its inflated variant about as long again, and every
process that builds a motion task
paid it: each training and evaluation worker of a sweep, each pytest-xdist worker. The clip is a pure
function of the motion's name and options, the framework's source and the versions of the solvers,
so a file keyed by all of them can stand in for the solve.

The key hashes every ``.py`` file of the package and every file under ``assets/`` (the robot the IK
solves for), with the MuJoCo, mink and NumPy versions: any edit to the code re-authors, which is
safer than a list of the modules authoring happens to import today. Files are written atomically
(``MotionClip.save``); a file that does not load is re-authored and replaced, with a warning.

``$CONTACTMIMIC_CLIP_CACHE`` names the folder (default ``$XDG_CACHE_HOME/contactmimic/clips``, else
``~/.cache/contactmimic/clips``); ``off`` turns the cache off. Written by us: the standard library has
no content-addressed file cache, and a dependency for forty lines is not worth it. Files of an
older source are not pruned (two checkouts may share the folder); delete the folder to reclaim them.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip

log = logging.getLogger(__name__)

CACHE_ENV = "CONTACTMIMIC_CLIP_CACHE"
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
KEYED_PACKAGES = ("mujoco", "mink", "numpy")


def cache_dir() -> Path | None:
    """The cache folder, or None when ``$CONTACTMIMIC_CLIP_CACHE`` is ``off``."""
    chosen = os.environ.get(CACHE_ENV, "").strip()
    if chosen.lower() == "off":
        return None
    if chosen:
        return Path(chosen).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "contactmimic" / "clips"


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "absent"


@functools.cache
def source_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 over the package's ``.py`` files, its ``assets/`` files (paths and bytes, in sorted
    order) and the solvers' versions: what an authored clip depends on."""
    digest = hashlib.sha256()
    files = sorted(
        p
        for p in root.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and (p.suffix == ".py" or "assets" in p.relative_to(root).parts)
    )
    for path in files:
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    for name in KEYED_PACKAGES:
        digest.update(f"{name}=={_package_version(name)}".encode())
    return digest.hexdigest()


def cache_path(folder: Path, key: str, digest: str) -> Path:
    return folder / f"{key}-{digest[:20]}.npz"


def cached_clip(key: str, author: Callable[[], MotionClip], *, digest: str | None = None) -> MotionClip:
    """The clip ``author()`` makes, read from the cache when a file for ``key`` and this source is
    there; otherwise authored and stored. A cache that cannot be written only costs the speed-up."""
    folder = cache_dir()
    if folder is None:
        return author()
    path = cache_path(folder, key, digest or source_digest())
    if path.is_file():
        try:
            return MotionClip.load(path)
        except (ConfigError, OSError, ValueError) as error:
            log.warning("clip cache: %s does not load (%s); authoring it again.", path, error)
    clip = author()
    try:
        clip.save(path)
    except OSError as error:
        log.warning("clip cache: cannot write %s (%s); set %s=off to silence this.", path, error, CACHE_ENV)
    return clip
