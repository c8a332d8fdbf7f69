"""Keyframed motion authoring for the G1: targets over time, solved frame by frame with mink.

A ``MotionSpec`` says where robot frames should be when (``Track``: keyframes of a site's position
and, optionally, its orientation), where the props are (fixed, or a free prop's pose over time) and
which contact bodies touch which prop parts when (``ContactWindow``). ``author`` turns it into a
``MotionClip`` at 50 fps:

1. each frame's targets are the keyframes interpolated with a minimum-jerk profile (positions) and
   a minimum-jerk slerp (orientations), so motions start and stop at rest;
2. mink solves the differential IK on the G1 (frame tasks on the tracked sites, a posture task
   toward the home pose, joint limits, and collision avoidance between every robot body and every
   prop part they must *not* touch at that frame, every hinge within ``MAX_JOINT_SPEED`` of the
   previous frame), warm-started from the previous frame;
3. the joint trajectories are smoothed (a 5-frame binomial filter, which removes solver jitter but
   not motion: the targets themselves are smooth);
4. contact labels and points come from the shared label code (``scene.label_clip``), never from
   the spec's windows: the windows steer the IK, the geometry decides the labels.

Sites: the tracked frames are the G1's IK sites (``assets/g1/sites.py``). A commanded contact puts
the geom's surface ``CONTACT_DEPTH`` into the part, so MuJoCo's contact detection (what the
simulator's sensors report) agrees with the geometric labels, which turn on within 1 cm.

Why mink: it is the maintained differential-IK library on MuJoCo (tasks, limits, collision
avoidance as QP inequalities); we only add the keyframe interpolation and the per-frame choice of
which pairs to keep apart.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.assets.g1.bodies import CONTACT_BODIES
from contactmimic.assets.g1.robot import ROOT_JOINT, add_g1, home_qpos
from contactmimic.assets.g1.sites import EXTRA_SITES, GEOM_SITES, SOLE_GEOMS, add_ik_sites, site_radius
from contactmimic.assets.props import PropCfg, add_prop, part_geoms, part_name
from contactmimic.errors import ConfigError, check
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.keyframes import FPS, MotionSpec
from contactmimic.motion.kinematics import Robot, clip_from_joints, posed_frames
from contactmimic.sim.spec import scene_spec

log = logging.getLogger(__name__)

CLEARANCE = 0.03
"""Smallest distance (m) the IK keeps between a robot body and a part it must not touch."""
IK_ITERATIONS = 12
DETECTION_RANGE = 0.25
"""Pairs closer than clearance + this are constrained. One IK step can move a hand many centimetres
(a position task closes its whole error at once), so a short range lets a pair that was out of
range at the start of a step end it deep in penetration."""
MAX_JOINT_SPEED = 4.0
"""The fastest (rad/s) the IK may move any hinge joint from one frame to the next. Without it the
QP can jump between solutions: free arms swung by the CoM task or pushed by collision avoidance
flipped at 12-30 rad/s (``lean_against_table``'s inflated variant, ``step_foot_on_chair``), a
reference no policy can follow. The library's keyframed motions need at most about 3.5 rad/s."""
IK_DT = 1.0
"""mink's step: its QP variable is a displacement (velocity x dt) while its collision-avoidance bound
is gain x (d - d_min) / dt, so only dt = 1 makes that bound a displacement bound (with dt = 0.02 it
lets a body approach 50x faster than the gap allows; found when inflated-geometry clips touched)."""


def ik_model(props: Sequence[PropCfg], inflate: float = 0.0) -> mujoco.MjModel:
    """The G1 with its IK sites and the props as mocap bodies (posed per frame), geoms of the props
    grown by ``inflate`` m (the inflated-geometry variant)."""
    spec = scene_spec(timestep=0.005, name="g1_ik")
    add_g1(spec)
    add_ik_sites(spec)
    for prop in props:
        body = add_prop(spec, dataclasses.replace(prop, free=False))
        body.mocap = True
        if inflate > 0:
            for geom in body.geoms:
                geom.size = [s + inflate for s in geom.size]
    return spec.compile()


@dataclass
class IkResult:
    qpos: np.ndarray
    """(T, nq) of the IK model (robot root and joints; props are mocap)."""
    site_error: dict[str, np.ndarray]
    """Site -> (T,) distance (m) between the solved site and its target (sites with a position cost)."""


def site_radius_or_zero(model: mujoco.MjModel, site: str) -> float:
    """The sphere a site stands for: its geom's radius, the hand capsule's at a hand tip, the foot
    capsules' at a toe, 0 for surface sites (soles, back)."""
    if site in GEOM_SITES:
        return site_radius(model, site)
    if site.endswith("_hand_tip"):
        return float(model.geom_size[model.geom(site.replace("_tip", "_collision")).id][0])
    if site.endswith("_toe"):
        return float(model.geom_size[model.geom(site.replace("_toe", "_foot4_collision")).id][0])
    return 0.0


def push_out_of_props(points_w: np.ndarray, props: Sequence[PropCfg], prop_poses, gap: float) -> np.ndarray:
    """(T, 3) ``points_w`` moved, frame by frame, out of every prop box grown by ``gap``, along the
    box axis of least penetration (props are boxes, so this is exact per box; a few passes settle
    points near two boxes). What keeps an inflated variant's tracked sites off the real props even
    where the IK's collision avoidance alone lets a fast-moving site through."""
    model = ik_model(props)
    data = mujoco.MjData(model)
    boxes = [g for g in range(model.ngeom) if model.body_mocapid[model.geom_bodyid[g]] >= 0]  # the props' geoms
    out = points_w.copy()
    mocap = [int(model.body_mocapid[model.body(p.body_name).id]) for p in props]
    for i in range(len(out)):
        for k, (pos, quat) in enumerate(prop_poses):
            data.mocap_pos[mocap[k]], data.mocap_quat[mocap[k]] = pos[i], quat[i]
        mujoco.mj_kinematics(model, data)
        for _ in range(3):
            for g in boxes:
                rot = data.geom_xmat[g].reshape(3, 3)
                local = rot.T @ (out[i] - data.geom_xpos[g])
                half = model.geom_size[g] + gap
                depth = half - np.abs(local)
                if (depth > 0).all():
                    axis = int(np.argmin(depth))
                    local[axis] = np.copysign(half[axis], local[axis] if local[axis] != 0 else 1.0)
                    out[i] = data.geom_xpos[g] + rot @ local
    return out


def solve_ik(
    spec: MotionSpec,
    *,
    inflate: float = 0.0,
    clearance: float = CLEARANCE,
    iterations: int = IK_ITERATIONS,
    com_path: np.ndarray | None = None,
    max_joint_speed: float | None = MAX_JOINT_SPEED,
    site_offsets: dict[str, np.ndarray] | None = None,
) -> IkResult:
    """Solve ``spec`` frame by frame (see the module docstring); ``inflate`` grows the props' geometry
    (and moves every tracked site's targets out of it, by the site's radius plus ``clearance``),
    ``clearance`` is the distance kept from parts a body must not touch, ``max_joint_speed`` (rad/s,
    None: unbounded) the fastest a hinge may move between frames, ``site_offsets`` (site: (T, 3) m)
    moves tracked sites' targets (the planned balance moves the pelvis)."""
    import mink  # imported here: only authoring needs the QP stack

    props = [p.cfg for p in spec.props]
    model = ik_model(props, inflate)
    for track in spec.tracks:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, track.site) < 0:
            raise ConfigError(
                f"motion {spec.name!r}: no site {track.site!r}; sites: {sorted(list(GEOM_SITES) + list(EXTRA_SITES))}."
            )
    t = spec.times()
    targets = {tr.site: tr.at(t) for tr in spec.tracks if tr.start is None}
    pending = {tr.site: tr for tr in spec.tracks if tr.start is not None}
    prop_poses = [p.track().at(t) for p in spec.props]

    def place(site: str, target: tuple[np.ndarray, np.ndarray | None]) -> tuple[np.ndarray, np.ndarray | None]:
        if inflate <= 0:
            return target
        gap = inflate + clearance + site_radius_or_zero(model, site)
        return push_out_of_props(target[0], props, prop_poses, gap), target[1]

    targets = {site: place(site, target) for site, target in targets.items()}
    configuration = mink.Configuration(model)
    q = home_qpos(model)
    for name, value in spec.posture.items():
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
            raise ConfigError(f"motion {spec.name!r}: posture joint {name!r} is not a G1 joint.")
        q[model.jnt_qposadr[model.joint(name).id]] = value
    posture = mink.PostureTask(model, cost=spec.posture_cost)
    posture.set_target(q)
    first_pos = targets["pelvis"][0] if "pelvis" in targets else None
    q0 = home_qpos(model)
    if first_pos is not None:  # start near the first pelvis target (the root sits above the pelvis geom)
        root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
        q0[root : root + 2] += first_pos[0, :2] - _home_site(model, "pelvis")[:2]
    configuration.update(q0)
    tasks = {
        tr.site: mink.FrameTask(
            tr.site,
            "site",
            position_cost=tr.position_cost,
            orientation_cost=tr.orientation_cost if tr.oriented else 0.0,
        )
        for tr in spec.tracks
    }
    limits_cache: dict[frozenset, list] = {}
    com = mink.ComTask(cost=0.0)
    com.set_target(np.zeros(3))
    body_geoms = _robot_body_geoms(model)
    part_ids = _part_geoms(model, props)
    out = np.zeros((len(t), model.nq))
    error = {tr.site: np.zeros(len(t)) for tr in spec.tracks if tr.position_cost > 0}
    mocap = [int(model.body_mocapid[model.body(p.body_name).id]) for p in props]
    # every hinge stays within MAX_JOINT_SPEED / FPS of its previous frame's value (the first frame,
    # converging from the home pose, is free); where the QP cannot keep that, within twice as much
    speed = [] if max_joint_speed is None else [FrameSpeedLimit(model, k * max_joint_speed / FPS) for k in (1.0, 2.0)]
    unbounded = 0
    for i, ti in enumerate(t):
        for bound in speed:
            bound.anchor(configuration.q)
        for p, (pos, quat) in enumerate(prop_poses):
            configuration.data.mocap_pos[mocap[p]] = pos[i]
            configuration.data.mocap_quat[mocap[p]] = quat[i]
        for site, track in list(pending.items()):
            if ti >= track.start - 1e-9:  # begins from where the last frame left the site
                targets[site] = place(site, track.resolved(configuration.data.site(site).xpos.copy()).at(t))
                tasks[site].set_position_cost(track.position_cost)
                tasks[site].set_orientation_cost(track.orientation_cost if track.oriented else 0.0)
                del pending[site]
            else:  # off: zero cost (mink still wants a target)
                tasks[site].set_position_cost(0.0)
                tasks[site].set_orientation_cost(0.0)
                tasks[site].set_target_from_configuration(configuration)
        for site, task in tasks.items():
            if site in pending:
                continue
            pos, quat = targets[site]
            rot = mink.SO3(quat[i]) if quat is not None else mink.SO3.identity()
            at = pos[i] + site_offsets[site][i] if site_offsets and site in site_offsets else pos[i]
            task.set_target(mink.SE3.from_rotation_and_translation(rot, at))
        commanded = spec.commanded(float(ti))
        if commanded not in limits_cache:
            limits_cache[commanded] = [
                mink.ConfigurationLimit(model),
                *_avoidance(mink, model, body_geoms, part_ids, commanded, clearance),
            ]
        com.set_cost(0.0)
        if com_path is not None and np.isfinite(com_path[i]).all():  # follow a given CoM path (NaN: free)
            com.set_target(com_path[i])
            com.set_cost(np.array([BALANCE_COST, BALANCE_COST, 0.0]))
        rounds = BALANCE_ROUNDS if spec.balance and com_path is None else 0
        for attempt in range(1 + rounds):
            for _ in range(iterations if i or attempt else 8 * iterations):
                configuration.update()
                step_tasks = [*tasks.values(), posture, com]
                vel = _solve_bounded(mink, configuration, step_tasks, limits_cache[commanded], speed if i else [])
                if vel is None:  # the speed bound conflicts with collision avoidance: solve without it
                    unbounded += 1
                    vel = mink.solve_ik(
                        configuration, step_tasks, IK_DT, "daqp", damping=1e-3, limits=limits_cache[commanded]
                    )
                configuration.integrate_inplace(vel, IK_DT)
            configuration.update()
            target = None if not rounds else balanced_com(model, configuration.data, commanded, body_geoms, part_ids)
            if target is None:  # the CoM is over the support, BALANCE_MARGIN inside
                break
            com.set_target(target)  # pull the CoM inside: the body leans before it leaves its feet
            com.set_cost(np.array([BALANCE_COST, BALANCE_COST, 0.0]))
        out[i] = configuration.q
        for site in error:
            if site in targets:
                error[site][i] = float(np.linalg.norm(configuration.data.site(site).xpos - targets[site][0][i]))
    if unbounded:
        log.info(
            "motion %r: %d IK solves could not keep the joint-speed bound and ran without it", spec.name, unbounded
        )
    return IkResult(qpos=out, site_error=error)


BALANCE_MARGIN = 0.03
"""The IK keeps the CoM's floor projection this far (m) inside the support polygon."""
MAX_COM_MARGIN = 0.10
"""A planned margin's upper bound (m): about half a sole's length, where no support is left to plan in."""
BALANCE_COST = 20.0
"""Cost of the CoM task (x, y) when the CoM must move inside; the site tasks' costs are 1-ish, so
balance wins over where a keyframe put the pelvis."""
BALANCE_ROUNDS = 3


def balanced_com(model: mujoco.MjModel, data: mujoco.MjData, commanded, body_geoms, part_ids) -> np.ndarray | None:
    """A CoM target BALANCE_MARGIN inside the support polygon (feet on the floor, plus the geoms of
    the bodies commanded onto a part), or None when the CoM is already there."""
    from contactmimic.motion.balance import FOOT_CONTACT_HEIGHT, _geom_bottoms, pulled_inside

    soles = [model.geom(f"{side}_{g}").id for side in ("left", "right") for g in SOLE_GEOMS]
    bottoms = np.concatenate([_geom_bottoms(model, data, g) for g in soles])
    support = [bottoms[bottoms[:, 2] < FOOT_CONTACT_HEIGHT, :2]]
    for body, _part in commanded:
        support.append(data.geom_xpos[body_geoms[body], :2])
    support = np.concatenate(support)
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    com = data.subtree_com[root_body].copy()
    inside = pulled_inside(com[:2], support, BALANCE_MARGIN)
    if inside is None:
        return None
    target = com.copy()
    target[:2] = inside
    return target


class FrameSpeedLimit:
    """A mink limit (duck-typed: ``compute_qp_inequalities``) keeping every hinge joint within
    ``bound`` rad of where it was at the previous frame (``anchor``), whatever the number of solves
    the frame takes (its balance rounds add more). Written here: mink's ``VelocityLimit`` bounds one
    solve's step, not a frame's total."""

    def __init__(self, model: mujoco.MjModel, bound: float) -> None:
        hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        self._qpos_adr = model.jnt_qposadr[hinges]
        self._projection = np.zeros((len(hinges), model.nv))
        self._projection[np.arange(len(hinges)), model.jnt_dofadr[hinges]] = 1.0
        self.bound = bound
        self._anchor = None

    def anchor(self, q: np.ndarray) -> None:
        self._anchor = q[self._qpos_adr].copy()

    def compute_qp_inequalities(self, configuration, dt: float):
        from mink.limits import Constraint

        offset = configuration.q[self._qpos_adr] - self._anchor  # where the hinges are in their box
        h = np.concatenate([self.bound - offset, self.bound + offset]).clip(min=0.0)
        return Constraint(G=np.vstack([self._projection, -self._projection]), h=h)


def _solve_bounded(mink, configuration, tasks: list, limits: list, speed: list) -> np.ndarray | None:
    """One IK step under ``limits`` and the first speed bound in ``speed`` the QP can keep (with no
    bounds given, under ``limits`` alone, whose failure raises as mink's does); None when it can keep
    none of them."""
    if not speed:
        return mink.solve_ik(configuration, tasks, IK_DT, "daqp", damping=1e-3, limits=limits)
    for bound in speed:
        try:
            return mink.solve_ik(configuration, tasks, IK_DT, "daqp", damping=1e-3, limits=[*limits, bound])
        except mink.NoSolutionFound:
            continue
    return None


def _home_site(model: mujoco.MjModel, site: str) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    mujoco.mj_kinematics(model, data)
    return data.site(site).xpos.copy()


def _robot_body_geoms(model: mujoco.MjModel) -> dict[str, list[int]]:
    from contactmimic.motion.labels import body_geoms

    return {b: body_geoms(model, links) for b, links in CONTACT_BODIES.items()}


def _part_geoms(model: mujoco.MjModel, props: Sequence[PropCfg]) -> dict[str, list[int]]:
    out = {}
    for prop in props:
        for part, geoms in part_geoms(prop).items():
            out[part_name(prop.body_name, part, num_props=len(props))] = [model.geom(g).id for g in geoms]
    return out


def _avoidance(mink, model, body_geoms, part_ids, commanded, clearance: float) -> list:
    """One collision-avoidance limit over every (body, part) pair not commanded to touch."""
    pairs = []
    for part, pg in part_ids.items():
        robot = [g for body, bg in body_geoms.items() if (body, part) not in commanded for g in bg]
        if robot:
            pairs.append((robot, pg))
    if not pairs:
        return []
    return [
        mink.CollisionAvoidanceLimit(
            model,
            geom_pairs=pairs,
            minimum_distance_from_collisions=clearance,
            collision_detection_distance=clearance + DETECTION_RANGE,
        )
    ]


def smooth(x: np.ndarray) -> np.ndarray:
    """(T, ...) a 5-tap binomial filter along time, ends held (removes solver jitter)."""
    if len(x) < 5:
        return x.copy()
    pad = np.concatenate([x[:1], x[:1], x, x[-1:], x[-1:]])
    w = np.array([1, 4, 6, 4, 1], dtype=float) / 16.0
    return sum(w[k] * pad[k : k + len(x)] for k in range(5))


INFLATE_MARGIN = 0.02
"""Inflated-geometry variants grow every prop geom by this much (m) ..."""
INFLATED_CLEARANCE = 0.012
"""... and keep this far from the grown geoms: >= 3.2 cm from the real ones, beyond the labels' 2 cm."""


def author(
    spec: MotionSpec,
    *,
    iterations: int = IK_ITERATIONS,
    lead_s: float = 0.0,
    com_margin: float = BALANCE_MARGIN,
    plan_from_s: float = 0.0,
) -> MotionClip:
    """The clip of ``spec``: IK, smoothing, labels from the geometry. ``lead_s`` > 0 plans the CoM
    over the support ``lead_s`` ahead and behind (``motion.anticipation``), ``com_margin`` m inside it,
    from ``plan_from_s`` on, instead of balancing frame by frame (``spec.balance``) or not at all
    (``planned_solve``)."""
    if lead_s <= 0:
        return _clip_from_ik(spec, solve_ik(spec, iterations=iterations), "")
    result = planned_solve(spec, lead_s, iterations=iterations, com_margin=com_margin, from_s=plan_from_s)
    return _clip_from_ik(spec, result, _plan_note(lead_s, com_margin, plan_from_s))


def _plan_note(lead_s: float, com_margin: float, from_s: float) -> str:
    inside = "" if com_margin == BALANCE_MARGIN else f", {com_margin:g} m inside"
    return f" (CoM planned {lead_s:g} s ahead{inside}{f', from {from_s:g} s' if from_s else ''})"


PELVIS_ROUNDS = 3
"""Corrections of the pelvis offset toward the planned CoM path (each one IK solve): the CoM follows
the pelvis by about 0.6-0.8 of its move, so three leave about 1 cm (step_foot_on_chair: 7.4, 2.9, 1.6,
0.9 cm of largest error after 0, 1, 2, 3)."""


def planned_solve(
    spec: MotionSpec,
    lead_s: float,
    *,
    follow: np.ndarray | None = None,
    com_margin: float = BALANCE_MARGIN,
    from_s: float = 0.0,
    **solve,
) -> IkResult:
    """``spec`` solved without the per-frame balance, its pelvis target moved so that the CoM follows
    the path ``anticipation.anticipated_com_path`` plans ``lead_s`` ahead, ``com_margin`` m inside the
    held support, from ``from_s`` on (``follow``, (T, 3), where finite, overrides that path: the inflated variant
    following its original on a prop). The pelvis
    carries the move, as the single-support keyframes' own shift does (``library.standing.SHIFT_Y``):
    the CoM task the per-frame balance uses moves the CoM fastest with the arms, and swung them at the
    IK's speed bound (docs/results/single_support/)."""
    from contactmimic.motion.anticipation import anticipated_com_path, bell_smooth

    check(
        0 < com_margin < MAX_COM_MARGIN,
        f"planned_solve: com_margin must be in (0, {MAX_COM_MARGIN:g}) m (a sole is about 0.2 m long), "
        f"got {com_margin}.",
    )
    check(
        0 <= from_s < spec.duration,
        f"planned_solve: from_s must be in [0, {spec.duration:g}) s (motion {spec.name!r}), got {from_s}.",
    )
    check(
        any(track.site == "pelvis" for track in spec.tracks),
        f"motion {spec.name!r}: a planned balance moves the pelvis target, and the spec has no pelvis track.",
    )
    free_spec = dataclasses.replace(spec, balance=False)
    result = solve_ik(free_spec, **solve)
    free = _clip_from_ik(spec, result, "")
    com_t3 = clip_com(free)
    path_t3 = anticipated_com_path(spec, free, lead_s, **_planning(spec, com_margin, from_s))
    target_t3 = np.where(np.isfinite(path_t3), path_t3, com_t3)
    if follow is not None:
        target_t3 = np.where(np.isfinite(follow), follow, target_t3)
    offset_t3 = np.zeros_like(com_t3)
    width = max(2, round(lead_s * FPS))
    for _ in range(PELVIS_ROUNDS):
        offset_t3[:, :2] += bell_smooth(target_t3[:, :2] - com_t3[:, :2], width)
        result = solve_ik(free_spec, site_offsets={"pelvis": offset_t3}, **solve)
        com_t3 = clip_com(_clip_from_ik(spec, result, ""))
    return result


def author_inflated(
    spec: MotionSpec,
    *,
    margin: float = INFLATE_MARGIN,
    clearance: float = INFLATED_CLEARANCE,
    iterations: int = IK_ITERATIONS,
    original: MotionClip | None = None,
    on_feet: bool = False,
    lead_s: float = 0.0,
    com_margin: float = BALANCE_MARGIN,
    plan_from_s: float = 0.0,
) -> MotionClip:
    """The inflated-geometry variant of ``spec``: the same targets solved with every prop grown by
    ``margin`` and no contact commanded, so the keypoints stay close to the original's while every
    body stays clear of the real props; labels from the real geometry (all off). With ``spec``
    balanced, the variant follows the original's CoM path (``original``: its clip, authored here
    when not given) in the frames where the original leans on a prop: its own support has no seat,
    so balancing it anew would keep it off the seat. Elsewhere its CoM is free.

    ``on_feet=True`` balances the variant on its feet alone instead (the balance IK with no prop in
    the support, the CoM kept ``BALANCE_MARGIN`` inside the soles): a posture the robot can hold
    without the prop, at the price of keypoints further from the original's (a forward lean where
    the original sits back). Without it, a seated motion's variant keeps the original's CoM behind
    the heels (``scripts/off_feasibility.py``), and the command "off" asks for a posture no
    controller can hold.

    ``lead_s`` > 0 plans the variant's free frames' CoM as ``author`` does (``motion.anticipation``),
    on its own feet, ``com_margin`` m inside it, from ``plan_from_s`` on; the original (``author(spec,
    lead_s=lead_s, com_margin=com_margin, plan_from_s=plan_from_s)`` when not given) then has it too."""
    check(margin > 0 and clearance > 0, "author_inflated: margin and clearance must be > 0.")
    plain = dataclasses.replace(spec, contacts=(), balance=spec.balance or on_feet)
    com_path = None
    if spec.balance and not on_feet:
        original = (
            original
            if original is not None
            else author(spec, iterations=iterations, lead_s=lead_s, com_margin=com_margin, plan_from_s=plan_from_s)
        )
        com_path = clip_com(original)
        com_path[~_needs_prop_support(original)] = np.nan
    note = f" (inflated geometry +{margin:g} m, contacts off{', balanced on the feet' if on_feet else ''})"
    if lead_s > 0:
        result = planned_solve(
            plain,
            lead_s,
            follow=com_path,
            com_margin=com_margin,
            from_s=plan_from_s,
            inflate=margin,
            clearance=clearance,
            iterations=iterations,
        )
        return _clip_from_ik(spec, result, note + _plan_note(lead_s, com_margin, plan_from_s))
    result = solve_ik(plain, inflate=margin, clearance=clearance, iterations=iterations, com_path=com_path)
    return _clip_from_ik(spec, result, note)


def _planning(spec: MotionSpec, margin: float = BALANCE_MARGIN, from_s: float = 0.0) -> dict:
    """What ``anticipation.anticipated_com_path`` needs of the IK: the robot model, the contact bodies'
    geoms, the balance margin and where the planning starts."""
    model = ik_model([])
    return {"model": model, "body_geoms": _robot_body_geoms(model), "margin": margin, "from_s": from_s}


def _needs_prop_support(clip: MotionClip) -> np.ndarray:
    """(T,) bool: frames whose CoM is not BALANCE_MARGIN inside the feet's own support, so the clip
    leans on a prop there. Only those frames make an inflated variant follow the original's CoM: where
    the feet alone carry the body, matching the CoM of an original pressed a few centimetres closer
    to the prop swung the free arms 30 cm back over the table (``lean_against_table``) at 12 rad/s."""
    from contactmimic.motion.balance import com_margin

    return com_margin(clip, props=False) > -BALANCE_MARGIN


def clip_com(clip: MotionClip) -> np.ndarray:
    """(T, 3) the robot's CoM along a clip (forward kinematics of the IK model)."""
    model = ik_model([])
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    return np.stack([data.subtree_com[root_body].copy() for _, data in posed_frames(model, clip)])


def _clip_from_ik(spec: MotionSpec, result: IkResult, note: str) -> MotionClip:
    from contactmimic.motion.scene import label_clip

    model = ik_model([p.cfg for p in spec.props])
    robot = Robot.from_model(model)
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names])
    joints = smooth(result.qpos[:, adr])
    root_pos = smooth(result.qpos[:, root : root + 3])
    root_quat = smooth(result.qpos[:, root + 3 : root + 7])
    root_quat /= np.linalg.norm(root_quat, axis=1, keepdims=True)
    t = spec.times()
    poses = [p.track().at(t) for p in spec.props]
    objects = {
        "object_names": tuple(p.cfg.body_name for p in spec.props),
        "object_pos_w": np.stack([pos for pos, _ in poses], axis=1) if poses else np.zeros((len(t), 0, 3)),
        "object_quat_w": np.stack([q for _, q in poses], axis=1) if poses else np.zeros((len(t), 0, 4)),
    }
    source = f"contactmimic authored motion {spec.name!r}{note}"
    clip = clip_from_joints(
        robot,
        fps=FPS,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joints,
        joint_names=robot.joint_names,
        source=source,
        license="Apache-2.0",
        objects=objects,
    )
    return label_clip(clip, [p.cfg for p in spec.props])
