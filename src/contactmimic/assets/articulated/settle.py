"""The settle check: an articulated object, alone in the scene, must stay still for 2 s.

An object that drifts with no hand present would let a policy "open" it without touching it, so
every procedural object and every import must pass this check before a task may load it. We run
it from the closed pose and from the demo's opening: a part must also stay where it is left
(a dishwasher door must not fall open under gravity).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.sim.spec import attach, scene_spec

SETTLE_SECONDS = 2.0
SETTLE_TOLERANCE = 2e-3
"""Metres (prismatic) or radians (revolute) the part may move in SETTLE_SECONDS."""


@dataclass(frozen=True)
class SettleReport:
    passed: bool
    max_drift: float
    """Largest |q(t) - q(0)| of the part joint over the check, over all starting poses."""
    max_free_drift: float
    """Largest displacement (m) of any free-floating body (objects must have none that move)."""
    reason: str = ""


def settle_check(
    object_spec: mujoco.MjSpec,
    joint: str,
    start_positions: tuple[float, ...] = (0.0,),
    *,
    seconds: float = SETTLE_SECONDS,
    tolerance: float = SETTLE_TOLERANCE,
    timestep: float = 0.002,
) -> SettleReport:
    """Simulate the object alone from each of ``start_positions`` of ``joint`` and report drift."""
    scene = scene_spec(timestep=timestep, name="settle")
    attach(scene, object_spec.copy(), prefix="obj/")
    try:
        model = scene.compile()
    except Exception as err:  # MjSpec raises a bare ValueError with MuJoCo's compiler message
        return SettleReport(False, float("inf"), float("inf"), f"the object does not compile: {err}")
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"obj/{joint}")
    if jid < 0:
        raise ConfigError(f"settle_check: no joint {joint!r} in the object.")
    adr = int(model.jnt_qposadr[jid])
    data = mujoco.MjData(model)
    steps = round(seconds / timestep)
    max_drift, max_free = 0.0, 0.0
    for q0 in start_positions:
        mujoco.mj_resetData(model, data)
        data.qpos[adr] = q0
        mujoco.mj_forward(model, data)
        xpos0 = data.xpos.copy()
        for _ in range(steps):
            mujoco.mj_step(model, data)
            if not np.isfinite(data.qpos).all():
                return SettleReport(False, float("inf"), float("inf"), f"the simulation diverged from q = {q0}.")
            max_drift = max(max_drift, abs(float(data.qpos[adr]) - q0))
        max_free = max(max_free, float(np.abs(data.xpos - xpos0).max()) if model.njnt > 1 else 0.0)
    if max_drift > tolerance:
        return SettleReport(
            False,
            max_drift,
            max_free,
            f"the part joint {joint!r} moved {max_drift:.4g} (> {tolerance}) in {seconds} s with "
            "no hand: raise its damping or friction loss, or check its limits and gravity.",
        )
    if model.njnt > 1 and max_free > 1e-2:
        return SettleReport(
            False,
            max_drift,
            max_free,
            f"a body moved {max_free:.3g} m in {seconds} s: the object has other unfixed joints.",
        )
    return SettleReport(True, max_drift, max_free)
