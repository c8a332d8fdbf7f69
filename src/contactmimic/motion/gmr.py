"""Importer of GMR (General Motion Retargeting, YanjieZe/GMR) robot motions: ``.pkl`` files holding
a dict with ``fps``, ``root_pos`` (T, 3), ``root_rot`` (T, 4) quaternions **xyzw**, ``dof_pos``
(T, J) in the robot model's joint order (GMR's ``unitree_g1`` is the 29-DoF Unitree order), and
optionally ``local_body_pos`` / ``link_body_list`` (ignored: forward kinematics of our model gives
the body poses). The motion is resampled to 50 fps (linear, slerp for the root).

Pickles can run code when loaded, so the file is read with an unpickler that only admits plain
containers, numbers, strings and numpy arrays, and refuses anything else with a clear error.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import ImportReport, Robot, resampled_clip

FPS_OUT = 50.0
_ALLOWED = (
    {
        ("builtins", name)
        for name in (
            "dict",
            "list",
            "tuple",
            "set",
            "frozenset",
            "int",
            "float",
            "str",
            "bytes",
            "bool",
            "complex",
            "NoneType",
            "bytearray",
        )
    }
    | {
        (module, name)
        for module in ("numpy.core.multiarray", "numpy._core.multiarray")
        for name in ("_reconstruct", "scalar")
    }
    | {
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.numeric", "_frombuffer"),
        ("_codecs", "encode"),
    }
)


class _SafeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (
            (module, name) not in _ALLOWED
            and not (module == "numpy" and name.endswith("DType"))
            and not module.startswith("numpy.dtypes")
        ):
            raise ConfigError(
                f"motion import: the pickle refers to {module}.{name}; a motion file holds only "
                "numbers, strings, lists, dicts and numpy arrays, so it is not loaded."
            )
        return super().find_class(module, name)


def load_data_pickle(path: str | Path, kind: str) -> dict:
    """A pickled dict of plain data (numbers, strings, containers, numpy arrays), refusing anything
    else before it is constructed (a pickle can run code); ``kind`` names the format in errors."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"motion import: no such file {path}.")
    try:
        with open(path, "rb") as f:
            data = _SafeUnpickler(f).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as err:
        raise ConfigError(f"motion import: {path.name} is not a readable pickle: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"motion import: {path.name} holds a {type(data).__name__}; a {kind} motion is a dict.")
    return data


def load_gmr_dict(path: str | Path) -> dict:
    data = load_data_pickle(path, "GMR")
    missing = [k for k in ("fps", "root_pos", "root_rot", "dof_pos") if k not in data]
    if missing:
        raise ConfigError(
            f"motion import: {path.name} lacks {missing}; a GMR motion has fps, root_pos, root_rot "
            f"(xyzw), dof_pos (it has {sorted(data)})."
        )
    return data


def import_gmr_pkl(path: str | Path, robot: Robot, *, fps_out: float = FPS_OUT) -> tuple[MotionClip, ImportReport]:
    path = Path(path)
    data = load_gmr_dict(path)
    fps = float(np.asarray(data["fps"]).reshape(()))
    root_pos, quat_xyzw, dof = (np.asarray(data[k], dtype=float) for k in ("root_pos", "root_rot", "dof_pos"))
    n, t = len(robot.joint_names), len(root_pos)
    if not fps > 0:
        raise ConfigError(f"motion import: {path.name} has fps {fps}; it must be > 0.")
    if root_pos.shape != (t, 3) or quat_xyzw.shape != (t, 4) or dof.shape != (t, n):
        raise ConfigError(
            f"motion import: {path.name} has root_pos {root_pos.shape}, root_rot {quat_xyzw.shape}, "
            f"dof_pos {dof.shape}; expected ({t}, 3), ({t}, 4), ({t}, {n}) for this robot's {n} joints."
        )
    if t < 2:
        raise ConfigError(f"motion import: {path.name} has {t} frame(s); a motion needs at least 2.")
    if not (np.isfinite(root_pos).all() and np.isfinite(quat_xyzw).all() and np.isfinite(dof).all()):
        raise ConfigError(f"motion import: {path.name} has non-finite values.")
    root_quat = quat_xyzw[:, [3, 0, 1, 2]]
    norms = np.linalg.norm(root_quat, axis=1)
    if np.abs(norms - 1).max() > 1e-3:
        raise ConfigError(
            f"motion import: {path.name} root_rot quaternions are not unit (norms {norms.min():.3f}.."
            f"{norms.max():.3f})."
        )
    clip = resampled_clip(robot, root_pos, root_quat, dof, fps_in=fps, fps_out=fps_out, source=f"gmr-pkl:{path.name}")
    ignored = [k for k in ("local_body_pos", "link_body_list") if data.get(k) is not None]
    derived = [
        f"resampled {fps:g} -> {fps_out:g} fps (slerp for the root)",
        "root_rot read as xyzw",
        f"joint order assumed to be the robot's ({robot.joint_names[0]}, ...): GMR files carry no names",
        "body poses by forward kinematics",
        "velocities by finite differences",
    ]
    if ignored:
        derived.append(f"ignored {ignored} (forward kinematics of this model instead)")
    return clip, ImportReport("gmr-pkl", clip.num_frames, fps_out, n, derived=derived)
