"""Scene composition over ``mujoco.MjSpec``: a ground scene, attaching robots and props, and the
sensors an env reads.

Everything an env reads comes from sensors where MuJoCo has one, so one bulk ``sensordata`` array
per step serves observations, rewards and metrics alike. The helpers here add those sensors with
predictable names (``<kind>:<object>``) and ``SensorIndex`` finds their columns after compiling.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import mujoco
import numpy as np
import torch

from contactmimic.errors import ConfigError, check, unknown_name
from contactmimic.sim import names as sensor_names

FLOOR_GEOM = "floor"


def scene_spec(*, timestep: float = 0.005, name: str = "scene", floor: bool = True) -> mujoco.MjSpec:
    """An empty scene with gravity, a light and (by default) a ground plane named ``floor``.

    Angles are radians (``compiler.degree = False``): MjSpec otherwise reads joint ranges in degrees.
    """
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = name
    spec.option.timestep = timestep
    spec.worldbody.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    if floor:
        spec.worldbody.add_geom(
            name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05], rgba=[0.8, 0.8, 0.8, 1.0]
        )
    return spec


def rotation_to_quat(rot) -> list[float]:
    """wxyz quaternion of a 3x3 rotation matrix (MjSpec takes orientations as quaternions)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).reshape(9))
    return quat.tolist()


def attach(
    scene: mujoco.MjSpec,
    child: mujoco.MjSpec,
    *,
    prefix: str,
    pos: Sequence[float] = (0, 0, 0),
    quat: Sequence[float] = (1, 0, 0, 0),
) -> mujoco.MjsBody:
    """Attach the bodies of ``child``'s worldbody to ``scene`` at ``pos``/``quat`` (wxyz), names
    prefixed with ``prefix`` (joints, actuators and sensors of the child come along, prefixed too).
    Returns the attached root body in ``scene``."""
    root = child.worldbody.first_body()
    if root is None:
        raise ConfigError(f"attach: the child spec {child.modelname!r} has no body to attach.")
    frame = scene.worldbody.add_frame(pos=list(pos), quat=list(quat))
    return frame.attach_body(root, prefix, "")


def _names(elements: Iterable) -> list[str]:
    return [e.name for e in elements]


def _require(kind: str, names: Iterable[str], valid: Iterable[str]) -> None:
    valid = set(valid)
    for name in names:
        if name not in valid:
            raise unknown_name(kind, name, valid)


_FRAME_SENSORS = {
    "pos": (sensor_names.framepos, mujoco.mjtSensor.mjSENS_FRAMEPOS),
    "quat": (sensor_names.framequat, mujoco.mjtSensor.mjSENS_FRAMEQUAT),
    "linvel": (sensor_names.framelinvel, mujoco.mjtSensor.mjSENS_FRAMELINVEL),
    "angvel": (sensor_names.frameangvel, mujoco.mjtSensor.mjSENS_FRAMEANGVEL),
}


def add_frame_sensors(
    spec: mujoco.MjSpec, objects: Sequence[str], *, of: str = "body", kinds: Sequence[str] = ("pos", "quat")
) -> None:
    """World-frame sensors per body (``of='body'``) or site (``of='site'``): ``kinds`` among ``pos``
    (``framepos:<name>``, 3), ``quat`` (``framequat:<name>``, wxyz, 4), ``linvel`` and ``angvel`` (3)."""
    check(of in ("body", "site"), f"add_frame_sensors: of must be 'body' or 'site', got {of!r}.")
    for kind in kinds:
        if kind not in _FRAME_SENSORS:
            raise unknown_name("frame sensor kind", kind, _FRAME_SENSORS)
    _require(of, objects, _names(spec.bodies if of == "body" else spec.sites))
    objtype = mujoco.mjtObj.mjOBJ_XBODY if of == "body" else mujoco.mjtObj.mjOBJ_SITE
    for obj in objects:
        for kind in kinds:
            name, stype = _FRAME_SENSORS[kind]
            spec.add_sensor(name=name(obj), type=stype, objtype=objtype, objname=obj)


def add_pd_actuator(
    spec: mujoco.MjSpec,
    *,
    joint: str,
    kp: float,
    kd: float = 0.0,
    name: str | None = None,
    ctrlrange: Sequence[float] | None = None,
    force: float | None = None,
) -> None:
    """A joint-space PD servo on ``joint``: force = kp (ctrl - q) - kd qdot, the control a position
    target (clamped to ``ctrlrange`` when given), the force clamped to +-``force`` when given.
    (MuJoCo's ``position`` shortcut writes the same gain and bias parameters.)"""
    spec.add_actuator(
        name=name or joint,
        target=joint,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        gainprm=[kp] + [0] * 9,
        biasprm=[0, -kp, -kd] + [0] * 7,
        ctrllimited=ctrlrange is not None,
        ctrlrange=list(ctrlrange or (0.0, 0.0)),
        forcelimited=force is not None,
        forcerange=[-(force or 0.0), force or 0.0],
    )


def add_joint_sensors(spec: mujoco.MjSpec, joints: Sequence[str]) -> None:
    """``jointpos:<joint>`` and ``jointvel:<joint>`` per hinge or slide joint."""
    _require("joint", joints, _names(spec.joints))
    for joint in joints:
        spec.add_sensor(
            name=sensor_names.jointpos(joint),
            type=mujoco.mjtSensor.mjSENS_JOINTPOS,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=joint,
        )
        spec.add_sensor(
            name=sensor_names.jointvel(joint),
            type=mujoco.mjtSensor.mjSENS_JOINTVEL,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            objname=joint,
        )


def add_actuator_force_sensors(spec: mujoco.MjSpec, actuators: Sequence[str]) -> None:
    """``actuatorfrc:<actuator>``: the force each actuator applied, in joint space."""
    _require("actuator", actuators, _names(spec.actuators))
    for act in actuators:
        spec.add_sensor(
            name=sensor_names.actuatorfrc(act),
            type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname=act,
        )


class SensorIndex:
    """Column ranges of named sensors in a compiled model's ``sensordata``."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self._slices: dict[str, slice] = {}
        for i in range(model.nsensor):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i)
            if name:
                adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
                self._slices[name] = slice(adr, adr + dim)

    @property
    def names(self) -> list[str]:
        return list(self._slices)

    def slice(self, name: str) -> slice:
        if name not in self._slices:
            raise unknown_name("sensor", name, self._slices)
        return self._slices[name]

    def columns(self, names: Sequence[str]) -> torch.Tensor:
        """(sum of dims,) long: the columns of ``names``, concatenated in order, for one gather."""
        check(len(names) > 0, "SensorIndex.columns needs at least one sensor name.")
        cols = [np.arange(self.slice(n).start, self.slice(n).stop) for n in names]
        return torch.from_numpy(np.concatenate(cols)).long()
