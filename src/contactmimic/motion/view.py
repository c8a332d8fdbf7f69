"""Render a motion clip to mp4 with its contacts highlighted: a kinematic replay in the clip's own
scene (``scene.clip_props``), each robot link of a contact body drawn red while that body's label is
on, each prop part drawn orange while a body touches it (labels, not the simulator: this shows what
the clip commands)."""

from __future__ import annotations

import logging
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.errors import ConfigError, check
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.labels import body_geoms
from contactmimic.video import make_renderer, write_mp4

log = logging.getLogger(__name__)

ROBOT_CONTACT_RGBA = np.array([0.9, 0.15, 0.1, 1.0])
PART_CONTACT_RGBA = np.array([1.0, 0.6, 0.1, 1.0])


def render_clip(clip: MotionClip, out: str | Path, *, width: int = 640, height: int = 480, fps: int = 25) -> int:
    """Write ``out`` (.mp4); returns the number of frames."""
    from contactmimic.assets.g1.bodies import CONTACT_BODIES
    from contactmimic.motion.checks import clip_scene

    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"motion view: the output must be an .mp4 file, got {out}.")
    check(
        width % 2 == 0 and height % 2 == 0 and width >= 64 and height >= 64,
        f"render size must be even and >= 64, got {width}x{height}.",
    )
    model, contact, frames = clip_scene(clip)
    data = mujoco.MjData(model)
    robot_geoms = [body_geoms(model, CONTACT_BODIES[b]) for b in clip.contact_body_names]
    part_geoms = [[model.geom(g).id for g in contact.parts[p]] for p in clip.part_names] if contact else []
    base_rgba = model.geom_rgba.copy()
    renderer = make_renderer(model, width, height)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = 2.6, 135.0, -15.0
    every = max(1, round(clip.fps / fps))
    images = []
    pelvis = model.body("pelvis").id
    for t in range(0, clip.num_frames, every):
        data.qpos[:] = frames[t]
        mujoco.mj_kinematics(model, data)
        model.geom_rgba[:] = base_rgba
        on = clip.contact_labels[t] if clip.contact_labels.size else np.zeros((0, 0), dtype=bool)
        for b, geoms in enumerate(robot_geoms):
            if on[b].any():
                model.geom_rgba[geoms] = ROBOT_CONTACT_RGBA
        for p, geoms in enumerate(part_geoms):
            if on[:, p].any():
                model.geom_rgba[geoms] = PART_CONTACT_RGBA
        camera.lookat[:] = data.xpos[pelvis] * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, 0.6])
        renderer.update_scene(data, camera)
        images.append(renderer.render().copy())
    renderer.close()
    model.geom_rgba[:] = base_rgba
    write_mp4(images, out, fps)
    log.info("rendered %d frames of %s to %s", len(images), clip.source, out)
    return len(images)
