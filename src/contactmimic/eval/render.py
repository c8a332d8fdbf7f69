"""Offscreen rendering of a demo replay to mp4 (MuJoCo's renderer, PyAV's H.264 encoder).

The replay is physical: the hand's PD targets follow the pure-geometry demo while the part moves
only through contact, exactly as the tests check; the video shows what the simulator did, not the
kinematic plan. Headless machines render through EGL: ``MUJOCO_GL=egl`` before MuJoCo is first
imported (the ``contactmimic`` command sets it when unset); where no GL can be had,
``RenderUnavailableError`` says so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError, check
from contactmimic.sim import names as sensor_names
from contactmimic.video import RenderUnavailableError, write_mp4
from contactmimic.video import make_renderer as _renderer

__all__ = ["RenderResult", "RenderUnavailableError", "render_demo", "render_policy"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RenderResult:
    video: Path
    frames: int
    final_opening: float
    """The part joint's value at the end of the physical replay."""
    still: Path | None


def _camera(model, data):
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    wid = model.body("right_wrist").id
    cam.lookat[:] = 0.5 * data.xpos[wid] + 0.5 * np.array([0.2, 0.0, data.xpos[wid][2]])
    cam.distance = 1.3
    cam.azimuth = 35.0  # from the front-left of the object (the hand's side, -x), looking at it
    cam.elevation = -25.0
    return cam


def render_demo(
    object_name: str,
    out: str | Path,
    *,
    width: int = 640,
    height: int = 360,
    fps: int = 25,
    still: str | Path | None = None,
) -> RenderResult:
    """Replay the demo of ``object_name`` (default name or imported directory) and write an mp4;
    ``still`` also saves the frame at the middle of the opening as a PNG."""
    import mujoco

    from contactmimic.assets.articulated.library import resolve_object
    from contactmimic.tasks.articulated.demo import grasp_and_demo
    from contactmimic.tasks.articulated.scene import OBJECT_PREFIX, articulated_spec

    check(
        width % 2 == 0 and height % 2 == 0 and width >= 64 and height >= 64,
        f"render size must be even and >= 64, got {width}x{height}.",
    )
    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"render: the output must be an .mp4 file, got {out}.")
    key, spec, info = resolve_object(object_name)
    grasp, demo = grasp_and_demo(key, lambda: (spec, info))
    model = articulated_spec(spec, info, grasp.mount).compile()
    data = mujoco.MjData(model)
    data.qpos[:] = grasp.qpos
    data.ctrl[:] = grasp.ctrl
    mujoco.mj_forward(model, data)
    renderer = _renderer(model, width, height)
    camera = _camera(model, data)
    substeps = round(demo.dt / model.opt.timestep)
    every = max(1, round(1.0 / (fps * demo.dt)))
    frames = []
    for t, target in enumerate(demo.hand_qpos):
        data.ctrl[:] = target
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        if t % every == 0:
            renderer.update_scene(data, camera)
            frames.append(renderer.render().copy())
    renderer.close()
    write_mp4(frames, out, fps)
    still_path = None
    if still is not None:
        from PIL import Image

        still_path = Path(still)
        still_path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(frames[len(frames) // 2]).save(still_path)
    final = float(data.qpos[model.jnt_qposadr[model.joint(OBJECT_PREFIX + info.joint).id]])
    log.info("rendered %d frames of %s to %s", len(frames), object_name, out)
    return RenderResult(video=out, frames=len(frames), final_opening=final, still=still_path)


def render_policy(
    checkpoint: str | Path,
    object_name: str,
    out: str | Path,
    *,
    damping: float = 1.0,
    width: int = 640,
    height: int = 360,
    fps: int = 25,
    stochastic: bool = False,
) -> RenderResult:
    """One episode of a trained policy on ``object_name`` at ``damping`` x nominal, as an mp4 with
    the opening fraction and the hand-handle contact force drawn on every frame."""
    import mujoco
    import torch
    from PIL import Image, ImageDraw

    from contactmimic.eval.articulated import make_eval_env
    from contactmimic.rl.runner import actor_from_checkpoint
    from contactmimic.tasks.articulated.scene import OBJECT_PREFIX

    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"play: the output must be an .mp4 file, got {out}.")
    env = make_eval_env(object_name, damping, 1, num_threads=1)
    actor = actor_from_checkpoint(checkpoint, env)
    info = env.object_info
    data = mujoco.MjData(env.model)
    renderer = _renderer(env.model, width, height)
    joint = env.sensors.columns([sensor_names.jointpos(f"{OBJECT_PREFIX}{info.joint}")])[0]
    handle = env.contact_sensor.spec.part_index("handle")
    every = max(1, round(1.0 / (fps * env.step_dt)))
    obs, frames, camera, done, t = env.get_observations(), [], None, False, 0
    with torch.inference_mode():
        while not done:
            data.qpos[:] = env.sim.qpos[0].numpy()
            mujoco.mj_forward(env.model, data)
            if camera is None:
                camera = _camera(env.model, data)
            if t % every == 0:
                renderer.update_scene(data, camera)
                image = Image.fromarray(renderer.render())
                opening = float(env.sensordata[0, joint]) / info.demo_opening
                force = float(env.contact.forces[0, :, handle].sum())
                ImageDraw.Draw(image).text(
                    (8, 8),
                    f"{object_name}  damping x{damping:g}  t={t * env.step_dt:4.2f} s\n"
                    f"opening {opening:5.2f} of demo   handle force {force:6.1f} N",
                    fill=(255, 255, 255),
                )
                frames.append(np.asarray(image).copy())
            obs, _, dones, _ = env.step(actor(obs, stochastic_output=stochastic))
            done, t = bool(dones[0]), t + 1
    renderer.close()
    final = float(env.sensordata[0, joint])
    env.close()
    write_mp4(frames, out, fps)
    return RenderResult(video=out, frames=len(frames), final_opening=final, still=None)
