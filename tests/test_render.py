"""Rendering: a demo replay becomes a playable mp4 (skipped where no OpenGL context can be made)."""

from __future__ import annotations

import pytest


def test_render_writes_an_mp4_of_the_replay(tmp_path):
    av = pytest.importorskip("av")
    from contactmimic.eval.render import RenderUnavailableError, render_demo
    from contactmimic.tasks.articulated import DEFAULT_OBJECTS

    try:
        result = render_demo("microwave", tmp_path / "m.mp4", width=160, height=96, fps=10, still=tmp_path / "m.png")
    except RenderUnavailableError as err:
        pytest.skip(f"no OpenGL here: {err}")
    # the open-loop replay lags the script under the calibrated load (objects.py), but opens the door
    assert 0.3 * DEFAULT_OBJECTS["microwave"].demo_opening < result.final_opening
    with av.open(str(result.video)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == result.frames and frames[0].shape == (96, 160, 3)
    assert frames[0].std() > 5  # a scene, not a blank frame
    assert (tmp_path / "m.png").stat().st_size > 0
    assert not list(tmp_path.glob("*.tmp"))
