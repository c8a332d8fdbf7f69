"""Balance that anticipates the support: the CoM moved over the foot that will carry it *before* the
other one leaves the floor, and kept there until after it is back.

The authoring IK's own balance (``authoring.balanced_com``) is per frame: it pulls the CoM inside the
support that the frame has. When a foot lifts, that support shrinks from two feet to one between two
frames, and the IK then swings the pelvis and arms at its joint-speed bound to bring the CoM over the
stance foot within about 0.1 s. The clip is quasi-statically balanced in every frame, yet the forces
it needs are not: ``step_foot_on_chair`` accelerates its pelvis sideways at up to 11 m/s^2 at the lift,
and the centre of pressure its motion requires (``balance.required_cop``) lies up to 0.7 m outside the
stance sole. No controller can follow that, and every policy trained on it tips over at the lift
(docs/results/single_support/).

Here the CoM path is planned over the whole clip instead: a support source (a sole on the floor, a
commanded contact body on its part) counts at frame t only when it is there over the whole window
[t - lead, t + lead]; the CoM of the clip solved without balance is moved ``authoring.BALANCE_MARGIN``
inside that support, and the move is smoothed with a bell of width ``lead``, so it starts about 1.5 lead
before the lift and is complete half a lead before it. ``authoring.planned_solve`` then moves the pelvis
target until the CoM follows that path. Written here: the support polygons and the CoM come from the clip's own
kinematics, and no library plans a CoM path over a keyframed clip's changing supports.
"""

from __future__ import annotations

import mujoco
import numpy as np

from contactmimic.assets.g1.robot import ROOT_JOINT
from contactmimic.assets.g1.sites import SOLE_GEOMS
from contactmimic.errors import check
from contactmimic.motion.balance import FOOT_CONTACT_HEIGHT, _geom_bottoms, pulled_inside
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.keyframes import MotionSpec
from contactmimic.motion.kinematics import posed_frames

FREE_BELOW_M = 1e-4
"""Frames whose planned CoM move is smaller than this (m) leave the CoM free (NaN in the path)."""
SIDES = ("left", "right")


def steady(active_ts: np.ndarray, half_window: int) -> np.ndarray:
    """(T, S) bool: ``active_ts`` held over every frame of [t - half_window, t + half_window] (the
    window clipped to the clip: a source active at the first frame has been active before it)."""
    count = len(active_ts)
    out = np.empty_like(active_ts)
    for t in range(count):
        out[t] = active_ts[max(0, t - half_window) : min(count, t + half_window + 1)].all(axis=0)
    return out


def bell_smooth(x_t: np.ndarray, width: int) -> np.ndarray:
    """(T, ...) ``x_t`` convolved with a bell of ``width`` frames (the minimum-jerk velocity profile,
    30 s^2 (1 - s)^2, normalized), ends held: a step becomes a minimum-jerk ramp of that width."""
    if width < 2:
        return x_t.copy()
    s = (np.arange(width) + 0.5) / width
    kernel = s**2 * (1.0 - s) ** 2
    kernel /= kernel.sum()
    half = width // 2
    pad = np.concatenate([np.repeat(x_t[:1], half, axis=0), x_t, np.repeat(x_t[-1:], width - half - 1, axis=0)])
    return sum(kernel[k] * pad[k : k + len(x_t)] for k in range(width))


def anticipated_com_path(
    spec: MotionSpec,
    base: MotionClip,
    lead_s: float,
    *,
    model: mujoco.MjModel,
    body_geoms: dict[str, list[int]],
    margin: float,
    from_s: float = 0.0,
) -> np.ndarray:
    """(T, 3) the CoM path for ``spec``'s solve, planned on ``base`` (its clip solved without balance)
    with the CoM ``margin`` m inside the held support: NaN in the frames where the CoM may stay free
    (see the module docstring). ``model`` is the authoring IK's robot (``authoring.ik_model``) and
    ``body_geoms`` its contact bodies' geoms, as the per-frame balance uses them.

    ``from_s`` > 0 plans only from that time on: the earlier frames keep ``base``'s CoM, and the move
    ramps in over the bell (from about half a lead before ``from_s``). A motion whose changes of support
    the registered clip already times well keeps them, and only a later posture (a squat held at the
    heels' edge) is moved inside."""
    check(lead_s > 0, f"anticipated_com_path: lead_s must be > 0, got {lead_s}.")
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    soles = {side: [model.geom(f"{side}_{g}").id for g in SOLE_GEOMS] for side in SIDES}
    bodies = sorted({w.body for w in spec.contacts})
    times = spec.times()
    check(
        len(times) == base.num_frames,
        f"anticipated_com_path: the base clip has {base.num_frames} frames, the spec {len(times)}.",
    )
    com_t3 = np.zeros((base.num_frames, 3))
    active_ts = np.zeros((base.num_frames, len(SIDES) + len(bodies)), dtype=bool)
    points: list[list[np.ndarray]] = []  # per frame, per source: (k, 2) floor-plane support points
    for t, data in posed_frames(model, base):
        com_t3[t] = data.subtree_com[root_body]
        frame = []
        for k, side in enumerate(SIDES):
            bottoms = np.concatenate([_geom_bottoms(model, data, g) for g in soles[side]])
            on_floor = bottoms[:, 2] < FOOT_CONTACT_HEIGHT
            frame.append(bottoms[on_floor, :2])
            active_ts[t, k] = bool(on_floor.any())
        commanded = {body for body, _part in spec.commanded(float(times[t]))}
        for j, body in enumerate(bodies):
            frame.append(data.geom_xpos[body_geoms[body], :2])
            active_ts[t, len(SIDES) + j] = body in commanded
        points.append(frame)
    half_window = max(1, round(lead_s * base.fps))
    held_ts = steady(active_ts, half_window)
    move_t2 = np.zeros((base.num_frames, 2))
    for t, frame in enumerate(points):
        sources = held_ts[t] if held_ts[t].any() else active_ts[t]  # nothing held (a hop): today's support
        support = np.concatenate([frame[k] for k in np.flatnonzero(sources)] or [np.zeros((0, 2))])
        target = pulled_inside(com_t3[t, :2], support, margin)
        if target is not None:
            move_t2[t] = target - com_t3[t, :2]
    move_t2[times < from_s - 0.5 / base.fps] = 0.0
    move_t2 = bell_smooth(move_t2, half_window)
    path_t3 = com_t3.copy()
    path_t3[:, :2] += move_t2
    path_t3[np.linalg.norm(move_t2, axis=1) < FREE_BELOW_M] = np.nan
    return path_t3
