"""Import a Unitree LAFAN-style G1 ``.csv``: no header; per row root xyz, root quaternion
**xyzw**, then the joints in the robot's order; 30 fps, resampled to 50 fps (linear, slerp for the
root)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import ImportReport, Robot, resampled_clip


def import_lafan_csv(
    path: str | Path, robot: Robot, *, fps_in: float = 30.0, fps_out: float = 50.0
) -> tuple[MotionClip, ImportReport]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    try:
        rows = np.loadtxt(path, delimiter=",", ndmin=2)
    except ValueError as err:
        raise ConfigError(
            f"motion import: {path.name} is not a numeric CSV (LAFAN-style G1 CSV has no header): {err}"
        ) from err
    n = len(robot.joint_names)
    if rows.shape[1] != 7 + n:
        raise ConfigError(
            f"motion import: {path.name} has {rows.shape[1]} columns; a G1 CSV has 7 + {n} "
            "(root xyz, root quaternion xyzw, joints)."
        )
    if not np.isfinite(rows).all():
        raise ConfigError(f"motion import: {path.name} has non-finite values.")
    root_pos, quat_xyzw, joints = rows[:, :3], rows[:, 3:7], rows[:, 7:]
    root_quat = quat_xyzw[:, [3, 0, 1, 2]]
    norms = np.linalg.norm(root_quat, axis=1)
    if np.abs(norms - 1).max() > 1e-3:
        raise ConfigError(
            f"motion import: {path.name} root quaternions are not unit (norms {norms.min():.3f}..{norms.max():.3f})."
        )
    clip = resampled_clip(
        robot, root_pos, root_quat, joints, fps_in=fps_in, fps_out=fps_out, source=f"lafan-csv:{path.name}"
    )
    return clip, ImportReport(
        "lafan-csv",
        clip.num_frames,
        fps_out,
        n,
        derived=[
            f"resampled {fps_in:g} -> {fps_out:g} fps (slerp for the root)",
            "body poses by forward kinematics",
            "velocities by finite differences",
        ],
    )
