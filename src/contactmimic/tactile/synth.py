"""A simulated generator of visual-tactile-action episodes in the CONTACTMIMIC dataset's shape.

Scene (MuJoCo): a pair of Cartesian arms (x, y, z slides, position-controlled) carrying two
dexterous hands with 6 actuated DoF each, like the Inspire hand: four fingers whose distal joint is
coupled 1:1 to the proximal one (a joint equality), and a thumb with a yaw and a flexion actuator.
Every taxel of the layout (``tactile/layout.py``, 1,062 per hand) is a MuJoCo touch sensor on a
box site on the palmar face of its segment (finger tip and nail on the distal segment, pad on the
proximal one, the thumb's middle pad at its base, the palm grid on the palm), with sites twice the
taxel pitch so neighbours share a contact the way an elastomer skin spreads it. Under the object
lies a pressure carpet: a 16 x 16 grid of touch sites on the table. The soft objects are MuJoCo
flex bodies: a towel (a 2-D cloth, 10 x 10 vertices, edges held by equality constraints) and a
sponge (a 3-D grid with trilinear degrees of freedom and linear elasticity, the discretization that
stays stable at a 1 ms step with the explicit integrator MuJoCo requires for flex elasticity). Two
cameras render offscreen: egocentric (the robot's head, behind and above the hands) and
third-person (about 1 m to the robot's left).

Motions are scripted teleoperation: reach above the object, press down and squeeze to a depth and
grip that set the pressure level (strong or weak), hold while wiping a little, release and lift;
timing, depth, grip and position carry per-episode noise and per-frame jitter. Raw taxel readings
are 4095 (1 - exp(-F / F0)) of the touch force F (N), a saturating curve like a piezo-resistive
taxel's, stored as uint16.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.errors import ConfigError, check
from contactmimic.sim.spec import add_pd_actuator
from contactmimic.tactile.layout import RAW_MAX, Region, TaxelLayout
from contactmimic.tactile.patch import ContactPatchModel

log = logging.getLogger(__name__)

OBJECTS = ("towel", "sponge")
LEVELS = ("strong", "weak")
TASKS = {(o, p): f"{o.capitalize()} {p.capitalize()}" for o in OBJECTS for p in LEVELS}
HANDS = ("left", "right")
FINGERS = ("index", "middle", "ring", "little")
ACTUATED = ("x", "y", "z", "index", "middle", "ring", "little", "thumb_yaw", "thumb_flex")
"""Per hand: the arm's three slides and the hand's six actuators (the state and action order)."""
CARPET = (16, 16)
CARPET_SIZE = 0.32  # m, square, centred under the object
OBJECT_TOP = {"towel": 0.008, "sponge": 0.045}  # m, resting height of the object's top surface
TOUCH_MODELS = ("patch", "sites")


@dataclass(frozen=True)
class SynthCfg:
    seconds: float = 2.0
    """Length of each episode."""
    fps: int = 30
    """Frame rate of the recorded data (physics runs at 1 ms)."""
    render: bool = True
    """Render both cameras (needs offscreen GL); without it the dataset has no image features."""
    width: int = 848
    height: int = 480
    strong_depth: float = 0.03
    """How far below the object's top the hands are driven when pressing strongly (m)."""
    weak_depth: float = 0.007
    strong_grip: float = 1.1
    """Finger flexion target when squeezing the sponge strongly (rad); on the towel, which is pressed
    flat rather than squeezed, the fingers flex to ``towel_grip_ratio`` of it."""
    weak_grip: float = 0.45
    towel_grip_ratio: float = 0.0
    touch: str = "patch"
    """Taxel model: ``patch`` (``tactile.patch``: contact forces spread over the pad by a Gaussian
    kernel, read as pressure) or ``sites`` (one MuJoCo touch sensor per taxel box, the first model)."""
    patch_sigma: float = 0.003
    """Spread of the skin's kernel (m), the ``patch`` model."""
    patch_pressure_scale: float = 5e4
    """P0 of the saturating pressure curve (Pa), the ``patch`` model."""
    taxel_noise: float = 6.0
    """Read noise of every taxel (raw counts, Gaussian), the ``patch`` model."""
    taxel_force_scale: float = 5.0
    """F0 of the saturating taxel curve (N), the ``sites`` model."""
    carpet_force_scale: float = 4.0

    def __post_init__(self) -> None:
        check(self.seconds > 0.3 and self.fps > 0, f"SynthCfg needs seconds > 0.3 and fps > 0, got {self}.")
        check(self.width % 2 == 0 and self.height % 2 == 0, "SynthCfg width and height must be even (H.264).")
        check(self.touch in TOUCH_MODELS, f"SynthCfg.touch must be one of {TOUCH_MODELS}, got {self.touch!r}.")


def _object_xml(kind: str) -> str:
    if kind == "towel":
        return (
            '<flexcomp name="towel" type="grid" count="14 14 1" spacing="0.016 0.016 0.016" pos="0 0 0.006" '
            'radius="0.003" dim="2" mass="0.08" rgba="0.3 0.5 0.9 1"><contact condim="3" selfcollide="none" '
            'solref="0.005 1"/><edge equality="true" damping="0.01"/></flexcomp>'
        )
    return (
        '<flexcomp name="sponge" type="grid" count="7 7 3" spacing="0.02 0.02 0.02" pos="0 0 0.023" '
        'radius="0.003" dim="3" mass="0.05" dof="trilinear" rgba="0.95 0.85 0.2 1"><contact condim="3" '
        'selfcollide="none" solref="0.005 1"/><elasticity young="1.5e4" poisson="0.2" damping="0.002"/></flexcomp>'
    )


def _taxel_site(body: mujoco.MjsBody, name: str, pos, pitch: float) -> None:
    body.add_site(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=[pitch, pitch, 0.004], rgba=[1, 0, 0, 0]
    )


def _region_sites(
    body: mujoco.MjsBody, region: Region, hand: str, center_y: float, face_z: float, pitch: float
) -> list[str]:
    """Sites of one region on a segment's palmar face (+z of the segment), rows along the segment (y)."""
    names = []
    for i in range(region.rows):
        for j in range(region.cols):
            name = f"taxel:{hand}:{region.start + i * region.cols + j}"
            x = (j - (region.cols - 1) / 2) * pitch
            y = center_y + (i - (region.rows - 1) / 2) * pitch
            _taxel_site(body, name, (x, y, face_z), pitch)
            names.append(name)
    return names


def _add_hand(spec: mujoco.MjSpec, hand: str, layout: TaxelLayout, y0: float, touch_sensors: bool) -> None:
    """One arm (x, y, z slides) and hand, palm facing down, fingers along +x (away from the robot)."""
    side = 1.0 if hand == "left" else -1.0
    base = spec.worldbody.add_body(name=f"{hand}_arm", pos=[-0.02, y0, 0.16], mass=1.0, inertia=[0.01, 0.01, 0.01])
    for axis, vec in zip("xyz", ([1, 0, 0], [0, 1, 0], [0, 0, 1]), strict=True):
        base.add_joint(
            name=f"{hand}_{axis}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=vec,
            damping=20.0,
            armature=0.5,
            range=[-0.2, 0.2],
        )
    # hand frame: x across the palm, y along the fingers, z out of the palm; world: fingers +x, palm down
    palm = base.add_body(name=f"{hand}_palm", quat=[0.0, 0.7071068, 0.7071068, 0.0])  # R = [[0,1,0],[1,0,0],[0,0,-1]]
    palm.add_geom(
        name=f"{hand}_palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.042, 0.048, 0.01],
        mass=0.4,
        rgba=[0.75, 0.75, 0.78, 1],
    )
    sites: dict[str, list[str]] = {}
    pal = layout.region("palm")
    sites["palm"] = _region_sites(palm, pal, hand, 0.0, 0.01, 0.005)
    for k, finger in enumerate(FINGERS):
        x = (-0.027 + 0.018 * k) * side
        prox = palm.add_body(name=f"{hand}_{finger}_proximal", pos=[x, 0.048, 0.0])
        prox.add_joint(
            name=f"{hand}_{finger}_flex",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[1, 0, 0],
            range=[0.0, 1.6],
            damping=0.05,
            armature=0.001,
        )
        prox.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0, 0.022, 0],
            size=[0.0085, 0.022, 0.006],
            mass=0.02,
            rgba=[0.75, 0.75, 0.78, 1],
        )
        dist = prox.add_body(name=f"{hand}_{finger}_distal", pos=[0, 0.044, 0.0])
        dist.add_joint(
            name=f"{hand}_{finger}_distal",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[1, 0, 0],
            range=[0.0, 1.6],
            damping=0.05,
            armature=0.001,
        )
        dist.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0, 0.017, 0],
            size=[0.0085, 0.017, 0.006],
            mass=0.01,
            rgba=[0.75, 0.75, 0.78, 1],
        )
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=f"{hand}_{finger}_distal",
            name2=f"{hand}_{finger}_flex",
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            data=[0, 1] + [0] * 10,
        )
        sites[f"{finger}_pad"] = _region_sites(prox, layout.region(f"{finger}_pad"), hand, 0.022, 0.006, 0.002)
        sites[f"{finger}_nail"] = _region_sites(dist, layout.region(f"{finger}_nail"), hand, 0.014, 0.006, 0.002)
        sites[f"{finger}_tip"] = _region_sites(dist, layout.region(f"{finger}_tip"), hand, 0.031, 0.006, 0.002)
    thumb = palm.add_body(name=f"{hand}_thumb_base", pos=[-0.05 * side, -0.01, 0.0])
    thumb.add_joint(
        name=f"{hand}_thumb_yaw",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        range=[-0.3, 1.2],
        damping=0.05,
        armature=0.001,
    )
    thumb.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.008, 0, 0], mass=0.01, rgba=[0.75, 0.75, 0.78, 1])
    tprox = thumb.add_body(name=f"{hand}_thumb_proximal", quat=[0.924, 0, 0, 0.383 * side])
    tprox.add_joint(
        name=f"{hand}_thumb_flex",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[1, 0, 0],
        range=[0.0, 1.2],
        damping=0.05,
        armature=0.001,
    )
    tprox.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0.02, 0],
        size=[0.009, 0.02, 0.007],
        mass=0.02,
        rgba=[0.75, 0.75, 0.78, 1],
    )
    tdist = tprox.add_body(name=f"{hand}_thumb_distal", pos=[0, 0.04, 0])
    tdist.add_joint(
        name=f"{hand}_thumb_distal",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[1, 0, 0],
        range=[0.0, 1.2],
        damping=0.05,
        armature=0.001,
    )
    tdist.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0.017, 0],
        size=[0.009, 0.017, 0.007],
        mass=0.01,
        rgba=[0.75, 0.75, 0.78, 1],
    )
    spec.add_equality(
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=f"{hand}_thumb_distal",
        name2=f"{hand}_thumb_flex",
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        data=[0, 1] + [0] * 10,
    )
    sites["thumb_middle"] = _region_sites(tprox, layout.region("thumb_middle"), hand, 0.005, 0.007, 0.002)
    sites["thumb_pad"] = _region_sites(tprox, layout.region("thumb_pad"), hand, 0.024, 0.007, 0.002)
    sites["thumb_nail"] = _region_sites(tdist, layout.region("thumb_nail"), hand, 0.014, 0.007, 0.002)
    sites["thumb_tip"] = _region_sites(tdist, layout.region("thumb_tip"), hand, 0.031, 0.007, 0.002)
    ordered = sorted((int(n.rsplit(":", 1)[1]), n) for names in sites.values() for n in names)
    check([i for i, _ in ordered] == list(range(layout.num_taxels)), "synth: the hand's sites do not cover the layout.")
    for _, name in ordered if touch_sensors else ():
        spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name)
    gains = {"x": 800.0, "y": 800.0, "z": 1500.0}
    for name in ACTUATED:
        joint = f"{hand}_{name}" if name in gains or name.startswith("thumb") else f"{hand}_{name}_flex"
        kp = gains.get(name, 1.5)
        add_pd_actuator(spec, name=f"{hand}_{name}", joint=joint, kp=kp, kd=0.1 * kp)


def synth_spec(kind: str, layout: TaxelLayout | None = None, touch_sensors: bool = False) -> mujoco.MjSpec:
    """The scene for ``kind`` (towel or sponge); ``touch_sensors`` adds a touch sensor per taxel site
    (the ``sites`` taxel model)."""
    if kind not in OBJECTS:
        raise ConfigError(f"synth object must be one of {OBJECTS}, got {kind!r}.")
    layout = layout or TaxelLayout.vendor()
    spec = mujoco.MjSpec.from_string(
        f'<mujoco model="tactile_{kind}"><option timestep="0.001" integrator="Euler"/>'
        '<visual><global offwidth="1280" offheight="720"/></visual>'
        '<worldbody><light pos="0 0 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>'
        '<geom name="table" type="plane" size="0.6 0.6 0.05" rgba="0.55 0.45 0.35 1"/>'
        f"{_object_xml(kind)}</worldbody></mujoco>"
    )
    rows, cols = CARPET
    cell = CARPET_SIZE / cols
    for r in range(rows):
        for c in range(cols):
            name = f"carpet:{r * cols + c}"
            spec.worldbody.add_site(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[cell / 2, cell / 2, 0.003],
                pos=[(c - (cols - 1) / 2) * cell, (r - (rows - 1) / 2) * cell, 0.0],
                rgba=[0, 0, 0, 0],
            )
            spec.add_sensor(
                name=name, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name
            )
    for hand, y0 in (("left", 0.11), ("right", -0.11)):
        _add_hand(spec, hand, layout, y0, touch_sensors)
    for body in spec.bodies:  # the arms carry the hands' weight: only the PD targets press
        if body.name.startswith(HANDS):
            body.gravcomp = 1.0
    return spec


@dataclass(frozen=True)
class Episode:
    frames: dict[str, np.ndarray]
    task: str


def _saturate(force: np.ndarray, scale: float) -> np.ndarray:
    return np.round(RAW_MAX * (1.0 - np.exp(-np.maximum(force, 0.0) / scale))).astype(np.uint16)


def _targets(phase: float, top: float, depth: float, grip: float, offset: np.ndarray, wipe: float) -> np.ndarray:
    """(9,) arm and hand targets of one hand at episode phase in [0, 1] (relative to its start pose)."""
    above = top + 0.03 - 0.16  # slide offset putting the palm ~3 cm above the object's top
    press = top - depth - 0.16 + 0.010  # palm bottom (half thickness 1 cm) driven ``depth`` below the top
    smooth = lambda s: s * s * (3 - 2 * s)  # noqa: E731
    if phase < 0.2:
        z, g = above * smooth(phase / 0.2), 0.1
    elif phase < 0.35:
        s = smooth((phase - 0.2) / 0.15)
        z, g = above + (press - above) * s, 0.1 + (grip - 0.1) * s
    elif phase < 0.75:
        z, g = press, grip
    else:
        s = smooth(min((phase - 0.75) / 0.2, 1.0))
        z, g = press + (0.0 - press) * s, grip * (1 - s)
    x = offset[0] + (wipe * np.sin(2 * np.pi * (phase - 0.35) / 0.2) if 0.35 <= phase < 0.75 else 0.0)
    return np.array([x, offset[1], z, g, g, g, g, 0.6 * g, 0.8 * g])


class Generator:
    """Episodes of one object kind; ``render`` adds the two camera streams."""

    def __init__(self, kind: str, cfg: SynthCfg = SynthCfg(), layout: TaxelLayout | None = None) -> None:
        self.kind, self.cfg = kind, cfg
        self.layout = layout or TaxelLayout.vendor()
        self.model = synth_spec(kind, self.layout, touch_sensors=cfg.touch == "sites").compile()
        self.data = mujoco.MjData(self.model)
        sensor = lambda name: self.model.sensor_adr[self.model.sensor(name).id]  # noqa: E731
        taxel_names = {h: [f"taxel:{h}:{i}" for i in range(self.layout.num_taxels)] for h in HANDS}
        if cfg.touch == "sites":
            self._taxels = {h: np.array([sensor(n) for n in names]) for h, names in taxel_names.items()}
        self.patch = ContactPatchModel(
            self.model,
            {h: [self.model.site(n).id for n in names] for h, names in taxel_names.items()},
            sigma=cfg.patch_sigma,
            pressure_scale=cfg.patch_pressure_scale,
            noise=cfg.taxel_noise,
        )
        self._carpet = np.array([sensor(f"carpet:{i}") for i in range(CARPET[0] * CARPET[1])])
        self._act = {h: [self.model.actuator(f"{h}_{n}").id for n in ACTUATED] for h in HANDS}
        self._qpos = {h: [self.model.jnt_qposadr[self.model.actuator_trnid[a, 0]] for a in self._act[h]] for h in HANDS}
        self._renderer = None
        if cfg.render:
            from contactmimic.video import make_renderer

            self._renderer = make_renderer(self.model, cfg.width, cfg.height)  # RenderUnavailableError without GL
        self._settle()

    def _settle(self) -> None:
        """Let the object come to rest once; every episode starts from this state."""
        mujoco.mj_resetData(self.model, self.data)
        for _ in range(400):
            mujoco.mj_step(self.model, self.data)
        self._rest = (self.data.qpos.copy(), self.data.qvel.copy() * 0)

    def _cameras(self) -> tuple[np.ndarray, np.ndarray]:
        cams = []
        for lookat, distance, azimuth, elevation in (
            ((0.05, 0.0, 0.0), 0.55, 180.0, -55.0),
            ((0.0, 0.0, 0.05), 1.0, -90.0, -20.0),
        ):
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:], cam.distance, cam.azimuth, cam.elevation = lookat, distance, azimuth, elevation
            self._renderer.update_scene(self.data, camera=cam)
            cams.append(self._renderer.render().copy())
        return cams[0], cams[1]

    def episode(self, level: str, rng: np.random.Generator) -> Episode:
        if level not in LEVELS:
            raise ConfigError(f"pressure level must be one of {LEVELS}, got {level!r}.")
        cfg, m, d = self.cfg, self.model, self.data
        d.qpos[:], d.qvel[:] = self._rest
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        depth = (cfg.strong_depth if level == "strong" else cfg.weak_depth) * rng.uniform(0.85, 1.15)
        grip = (cfg.strong_grip if level == "strong" else cfg.weak_grip) * rng.uniform(0.85, 1.15)
        if self.kind == "towel":
            grip *= cfg.towel_grip_ratio
        offsets = {h: rng.uniform(-0.01, 0.01, 2) for h in HANDS}
        wipe = rng.uniform(0.0, 0.012)
        frames_n = round(cfg.seconds * cfg.fps)
        substeps = round(1.0 / (cfg.fps * m.opt.timestep))
        out = {
            k: []
            for k in (
                "observation.tactile.left",
                "observation.tactile.right",
                "observation.tactile_carpet",
                "observation.state",
                "action",
            )
        }
        if self._renderer is not None:
            out |= {"observation.images.egocentric": [], "observation.images.third_person": []}
        top = OBJECT_TOP[self.kind]
        for f in range(frames_n):
            phase = f / max(frames_n - 1, 1)
            action = np.concatenate([_targets(phase, top, depth, grip, offsets[h], wipe) for h in HANDS])
            action = action + rng.normal(0.0, 0.002, action.shape)  # teleoperator jitter
            for i, h in enumerate(HANDS):
                d.ctrl[self._act[h]] = action[9 * i : 9 * (i + 1)]
            # sensors (the carpet's, and the taxels' in the ``sites`` model) only on the recorded substep
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            for _ in range(substeps - 1):
                mujoco.mj_step(m, d)
            m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            mujoco.mj_step(m, d)
            if not np.isfinite(d.qacc).all():
                raise RuntimeError(f"synth: the {self.kind} simulation diverged at frame {f}.")
            if cfg.touch == "patch":
                raw = self.patch.raw(d, rng)
            else:
                raw = {h: _saturate(d.sensordata[self._taxels[h]], cfg.taxel_force_scale) for h in HANDS}
            out["observation.tactile.left"].append(raw["left"])
            out["observation.tactile.right"].append(raw["right"])
            out["observation.tactile_carpet"].append(
                _saturate(d.sensordata[self._carpet], cfg.carpet_force_scale).reshape(CARPET)
            )
            out["observation.state"].append(np.concatenate([d.qpos[self._qpos[h]] for h in HANDS]).astype(np.float32))
            out["action"].append(action.astype(np.float32))
            if self._renderer is not None:
                ego, third = self._cameras()
                out["observation.images.egocentric"].append(ego)
                out["observation.images.third_person"].append(third)
        frames = {k: np.stack(v) for k, v in out.items()}
        frames["pressure"] = np.full(frames_n, 1 if level == "strong" else 0, dtype=np.int64)
        return Episode(frames, TASKS[(self.kind, level)])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()


def state_names() -> list[str]:
    return [f"{h}_{n}" for h in HANDS for n in ACTUATED]


def synth_dataset(out: str | Path, episodes_per_task: int, cfg: SynthCfg = SynthCfg(), seed: int = 0) -> dict:
    """Write ``episodes_per_task`` episodes of each of the four tasks to a dataset at ``out``.

    Episode k draws its noise from its own generator, seeded by (``seed``, k), so a dataset the same
    command was writing when it was stopped continues: the episodes already there are kept (each
    is written atomically) and only the missing ones are generated, identical to an uninterrupted
    run's."""
    from contactmimic.tactile.dataset import DatasetWriter, tactile_features

    check(episodes_per_task >= 1, f"episodes_per_task must be >= 1, got {episodes_per_task}.")
    features = tactile_features(
        state_names=state_names(),
        action_names=state_names(),
        image_shape=(cfg.height, cfg.width),
        carpet_shape=CARPET,
        fps=cfg.fps,
    )
    if not cfg.render:
        features = {k: v for k, v in features.items() if v["dtype"] != "video"}
    writer = DatasetWriter(Path(out), features, cfg.fps, robot_type="cartesian_arms_two_inspire_like_hands")
    plan = [(kind, level) for kind in OBJECTS for level in LEVELS for _ in range(episodes_per_task)]
    have = writer.num_episodes
    check(have <= len(plan), f"dataset {out} already holds {have} episodes, more than the {len(plan)} asked for.")
    for k, (kind, level) in enumerate(plan[:have]):
        check(
            writer.episode_task(k) == TASKS[(kind, level)],
            f"dataset {out} was written with other settings (episode {k} is not {TASKS[(kind, level)]!r}); "
            "continue it with the same command or write a new dataset.",
        )
    written = have
    for kind in OBJECTS:
        todo = [k for k in range(have, len(plan)) if plan[k][0] == kind]
        if not todo:
            continue
        gen = Generator(kind, cfg)
        try:
            for k in todo:
                episode = gen.episode(plan[k][1], np.random.default_rng((seed, k)))
                writer.add_episode(episode.frames, episode.task)
                written += 1
                log.info("synth: %s episode %d written", episode.task, written)
        finally:
            gen.close()
    return {
        "out": str(out),
        "episodes": written,
        "frames": written * round(cfg.seconds * cfg.fps),
        "render": cfg.render,
        "continued_from": have,
    }
