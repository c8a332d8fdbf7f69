"""Offscreen rendering and mp4 video files through PyAV: atomic H.264 writing and frame reading
(renders, policy videos, datasets)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from contactmimic.atomic import replacing
from contactmimic.errors import ConfigError, check


class RenderUnavailableError(RuntimeError):
    """No OpenGL context could be created (install libegl1 libegl-mesa0 libgl1, use MUJOCO_GL=egl)."""


def make_renderer(model, width: int, height: int):
    """A ``mujoco.Renderer``, or RenderUnavailableError saying how to get offscreen GL."""
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # the GL backends raise assorted errors when no display/driver exists
        backend = os.environ.get("MUJOCO_GL")
        raise RenderUnavailableError(
            f"cannot create an offscreen GL context (MUJOCO_GL={backend}): "
            f"{err}. Install libegl1 libegl-mesa0 libgl1 and use MUJOCO_GL=egl."
        ) from err


def write_mp4(frames: list[np.ndarray], path: Path, fps: int) -> None:
    """Encode RGB frames (H, W, 3) uint8 as H.264 mp4, atomically (temporary file, then rename)."""
    import av

    check(len(frames) > 0, "write_mp4: no frames.")
    with replacing(path) as tmp, av.open(tmp, mode="w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.height, stream.width = frames[0].shape[:2]
        stream.pix_fmt = "yuv420p"
        for frame in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def read_mp4(path: str | Path) -> np.ndarray:
    """(T, H, W, 3) uint8 RGB frames of an mp4."""
    import av

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"video {path} does not exist.")
    with av.open(str(path)) as container:
        return np.stack([f.to_ndarray(format="rgb24") for f in container.decode(video=0)])


def count_mp4_frames(path: str | Path) -> int:
    """Decoded frame count of an mp4 (decoding, not the container's estimate)."""
    import av

    with av.open(str(path)) as container:
        return sum(1 for _ in container.decode(video=0))
