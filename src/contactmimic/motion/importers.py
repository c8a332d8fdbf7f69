"""Import a robot motion file into a ``MotionClip``, by file type (the CLI's ``motion import``).

- BeyondMimic / mjlab ``.npz`` (``beyondmimic.py``), or a clip this project already wrote;
- Unitree LAFAN-style G1 ``.csv`` (``lafan.py``);
- GMR ``.pkl`` (``gmr.py``): ``fps``, ``root_pos``, ``root_rot`` (xyzw), ``dof_pos`` in the
  robot's order; resampled to 50 fps.

Everything maps by name. Where a format lacks body poses or velocities, forward kinematics of the
robot model (``kinematics.py``) fills them, and velocities are finite differences.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError, reading
from contactmimic.motion.beyondmimic import import_beyondmimic
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.gmr import import_gmr_pkl
from contactmimic.motion.kinematics import ImportReport, Robot
from contactmimic.motion.lafan import import_lafan_csv


def import_motion(path: str | Path, robot: Robot) -> tuple[MotionClip, ImportReport]:
    """Import by file type: ``.npz`` (BeyondMimic/mjlab, or an already converted clip), ``.csv`` (LAFAN),
    ``.pkl`` (GMR)."""
    path = Path(path)
    if path.suffix in (".csv", ".npz", ".pkl") and not path.is_file():
        raise ConfigError(f"motion import: no such file {path} (or it is not a file).")
    with reading(path, f"motion file ({path.suffix})"):
        return _import(path, robot)


def _import(path: Path, robot: Robot) -> tuple[MotionClip, ImportReport]:
    if path.suffix == ".csv":
        return import_lafan_csv(path, robot)
    if path.suffix == ".pkl":
        return import_gmr_pkl(path, robot)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            is_clip = "meta" in data.files
        if is_clip:
            clip = MotionClip.load(path).validate(joint_names=robot.joint_names)
            return clip, ImportReport("contactmimic-clip", clip.num_frames, clip.fps, len(clip.joint_names))
        return import_beyondmimic(path, robot)
    raise ConfigError(
        f"motion import: {path} has an unsupported file type {path.suffix!r}; supported: "
        ".npz (BeyondMimic/mjlab), "
        ".csv (LAFAN-style G1), .pkl (GMR)."
    )
