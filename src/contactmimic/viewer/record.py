"""One episode of a ``PlaySession`` rendered offscreen to mp4 (MuJoCo's renderer, PyAV): what
``play --out FILE.mp4`` writes, for either system and any policy source (shipped, ONNX, checkpoint)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.video import make_renderer, write_mp4
from contactmimic.viewer.session import HandSession, HumanoidSession, PlaySession


def record_episode(
    session: PlaySession,
    out: str | Path,
    *,
    width: int = 640,
    height: int = 360,
    fps: int = 25,
    max_seconds: float = 30.0,
) -> int:
    """Run ``session`` until its episode ends (at most ``max_seconds``) and write the mp4; returns frames."""
    from PIL import Image, ImageDraw

    out = Path(out)
    if out.suffix != ".mp4":
        raise ConfigError(f"play: the output must be an .mp4 file, got {out}.")
    renderer = make_renderer(session.env.model, width, height)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    body = "pelvis" if isinstance(session, HumanoidSession) else "right_wrist"
    camera.distance, camera.azimuth, camera.elevation = (3.0, 100.0, -15.0) if body == "pelvis" else (1.3, 35.0, -25.0)
    every = max(1, round(1.0 / (fps * session.env.step_dt)))
    frames, t = [], 0
    try:
        while t * session.env.step_dt < max_seconds:
            data = session.render_data()
            camera.lookat[:] = data.xpos[session.env.model.body(body).id]
            if t % every == 0:
                renderer.update_scene(data, camera)
                image = Image.fromarray(renderer.render())
                ImageDraw.Draw(image).text((8, 8), _caption(session), fill=(255, 255, 255))
                frames.append(np.asarray(image).copy())
            t += 1
            if session.step_once():
                break
    finally:
        renderer.close()
    write_mp4(frames, out, fps)
    return len(frames)


def _caption(session: PlaySession) -> str:
    if isinstance(session, HumanoidSession):
        on = [b for b, c in zip(session.bodies, session.commanded(), strict=True) if c]
        return f"frame {session.frame}  contact command: {', '.join(on) or 'none'}"
    if isinstance(session, HandSession):
        m = session.measure()
        return (
            f"{session.object_name}  damping x{session.damping:g}  opening {m['opening']:5.2f} of demo  "
            f"handle force {m['handle_force']:6.1f} N"
        )
    return ""
