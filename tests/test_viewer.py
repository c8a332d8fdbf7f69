"""The viewer's session, without a GUI: the contact command override reaches the command and the
policy's observation, "start here" starts episodes at a frame, the damping slider's method changes
the simulated part's damping (and keeps it across resets), an ONNX policy acts as its checkpoint
does, and bad input (a missing policy, an unknown object, a port in use) gets one line."""

from __future__ import annotations

import socket

import numpy as np
import pytest
import torch

from contactmimic.cli import main
from contactmimic.errors import ConfigError
from contactmimic.policies import resolve_policy, shipped_policies
from contactmimic.viewer.policy import load_policy
from contactmimic.viewer.session import HandSession, HumanoidSession, make_session

WIPE = "wipe_whiteboard"
HAND = "pica-drawer_wide"


@pytest.fixture(scope="module")
def humanoid():
    session = make_session(load_policy(WIPE))
    yield session
    session.close()


def test_the_shipped_policies_are_in_the_package():
    shipped = shipped_policies()
    assert {WIPE, HAND, "pica-door_left"} <= set(shipped)
    assert all(path.stat().st_size < 4_000_000 for path in shipped.values())


def test_contact_override_reaches_the_command_and_the_observation(humanoid):
    s = humanoid
    assert isinstance(s, HumanoidSession) and s.commanded_bodies == ["right_wrist"]
    wrist = s.bodies.index("right_wrist")
    labels = s.command.state.labels[: s.num_frames, wrist].any(dim=-1)
    touching, free = int(torch.nonzero(labels)[0]), 0
    assert not bool(labels[free])
    layout = dict(s.env.observation_manager.layout["actor"])
    names = [n for n, _ in s.env.observation_manager.layout["actor"]]
    start = sum(layout[n] for n in names[: names.index("contact_command")])

    def observed() -> np.ndarray:  # the policy's view of the command, (B, P) as the sensor orders it
        return s.env.get_observations()["actor"][0, start : start + layout["contact_command"]].numpy()

    s.start_here(free)
    assert s.frame == free and not s.commanded()[wrist]
    s.set_contact("right_wrist", "on")
    assert s.commanded()[wrist] and observed().reshape(len(s.bodies), -1)[wrist].any()
    s.step_once()
    assert s.commanded()[wrist]  # it holds while the clip moves on
    s.start_here(touching)
    assert s.frame == touching and s.commanded()[wrist]
    s.set_contact("right_wrist", "off")
    assert not s.commanded()[wrist] and not observed().reshape(len(s.bodies), -1)[wrist].any()
    s.set_contact("right_wrist", "clip")
    assert s.commanded()[wrist]
    assert not s.commanded()[s.bodies.index("torso")]  # other bodies follow the clip throughout
    with pytest.raises(ConfigError, match=r"(?i)unknown contact body 'nose'"):
        s.set_contact("nose", "on")
    with pytest.raises(ConfigError, match=r"(?i)unknown contact mode 'maybe'"):
        s.set_contact("right_wrist", "maybe")


def test_start_here_holds_for_later_episodes_and_the_plot_records(humanoid):
    s = humanoid
    s.start_here(100)
    s.step_once()
    assert s.frame == 101 and len(s.plot) == 1
    t, measured = s.plot_series("right_wrist.measured")
    assert t.shape == measured.shape == (1,)
    s.reset()
    assert s.frame == 100 and len(s.plot) == 0
    with pytest.raises(ConfigError, match="frame must be in"):
        s.start_here(10_000)
    assert s.advance(0.0) == 0
    s.paused = True
    assert s.advance(1.0) == 0
    s.paused = False
    assert s.advance(3 * s.env.step_dt + 1e-9) == 3  # wall time buys control steps at speed 1


def test_damping_slider_sets_the_parts_damping_across_resets():
    s = make_session(load_policy(HAND))
    assert isinstance(s, HandSession) and s.object_name == "drawer_wide"
    nominal = s.part_damping()
    s.set_damping(4.0)
    assert s.part_damping() == pytest.approx(4.0 * nominal)
    s.reset()
    assert s.part_damping() == pytest.approx(4.0 * nominal)
    for _ in range(3):
        s.step_once()
    assert set(s.plot[-1]) == {"t", "opening", "handle_force"}
    with pytest.raises(ConfigError, match=r"damping must be in \[1, 8\]"):
        s.set_damping(9.0)
    with pytest.raises(ConfigError, match=r"(?i)unknown object 'fridge'"):
        s.set_object("fridge")
    s.set_object("door_left")
    assert s.object_name == "door_left" and s.part_damping() == pytest.approx(4.0 * s._nominal)
    s.close()


def test_onnx_policy_acts_as_its_checkpoint(tmp_path):
    from dataclasses import replace

    from contactmimic.rl.configs import TrainCfg
    from contactmimic.rl.recipes import tracking_recipe
    from contactmimic.runs.export import export_onnx
    from contactmimic.runs.train import train

    cfg = replace(tracking_recipe(), iterations=1, num_steps_per_env=4, init_std=0.3)
    assert isinstance(cfg, TrainCfg)
    run = train("motion-wipe_whiteboard", cfg, num_envs=4, num_threads=1, run_dir=tmp_path / "run")
    checkpoint = sorted(run.glob("model_*.pt"))[-1]
    onnx_path = export_onnx(checkpoint, tmp_path / "policy.onnx")
    by_checkpoint, by_onnx = load_policy(str(checkpoint)), load_policy(str(onnx_path))
    assert by_onnx.task == by_checkpoint.task == "motion-wipe_whiteboard"
    s = make_session(by_checkpoint)
    obs = s.env.get_observations()
    with torch.inference_mode():
        expected = by_checkpoint.actor(s.env)(obs)
        got = by_onnx.actor(s.env)(obs)
    torch.testing.assert_close(got, expected, atol=1e-5, rtol=1e-5)
    s.close()


def test_bad_policies_and_objects_get_one_line(tmp_path, capsys):
    cases = [
        (["play", "no_such_policy"], "unknown policy 'no_such_policy'"),
        (["play", str(tmp_path / "missing.pt")], "no policy file"),
        (["play", WIPE, "--object", "drawer_wide", "--out", str(tmp_path / "x.mp4")], "--object is for hand policies"),
        (["play", HAND, "--object", "fridge", "--out", str(tmp_path / "x.mp4")], "Unknown object 'fridge'"),
        (["play", HAND, "--viewer", "vr"], "--viewer must be one of"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], (argv, err)
    with pytest.raises(ConfigError, match="shipped"):
        resolve_policy("nothing")


def test_a_port_in_use_gets_one_line(capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["play", WIPE, "--viewer", "web", "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"cannot serve on 127.0.0.1:{port}" in err[0]


def test_play_renders_an_episode_to_mp4(tmp_path):
    import av

    out = tmp_path / "hand.mp4"
    assert main(["play", HAND, "--damping", "2", "--out", str(out)]) == 0
    with av.open(str(out)) as video:
        assert video.streams.video[0].frames > 5


def test_native_viewer_keys_call_the_session(humanoid):
    from contactmimic.viewer.native import KEY_SPACE, key_action

    s = humanoid
    s.paused = False
    assert key_action(s, KEY_SPACE) == "pause" and s.paused
    assert key_action(s, ord("3")) == "right_wrist off" and s.modes["right_wrist"] == "off"
    assert key_action(s, ord("1")) == "right_wrist clip"
    assert key_action(s, ord("=")) == "speed 2" and s.speed == 2.0
    steps = s.steps
    assert key_action(s, ord("N")) == "step" and s.steps == steps + 1
    assert key_action(s, ord("Q")) is None
    s.speed, s.paused = 1.0, False


def test_web_viewer_opens_paused_and_steps_only_when_asked(humanoid):
    from contactmimic.viewer.web import WebViewer

    viewer = WebViewer(humanoid, port=0, paused=True)
    try:
        assert humanoid.paused and viewer.pause.value
        steps = humanoid.steps
        viewer.tick(1.0)  # a second of wall time while paused: no step
        assert humanoid.steps == steps
        viewer._locked(humanoid.step_once)
        viewer.tick(0.0)  # the step is drawn, the plot updated at once while paused
        assert humanoid.steps == steps + 1
        viewer.pause.value = False
        assert _wait_for(lambda: not humanoid.paused)
        viewer.tick(0.2)
        assert humanoid.steps > steps + 1
    finally:
        viewer.close()
        humanoid.paused = False


def _wait_for(predicate, timeout: float = 5.0) -> bool:
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.01)
    return predicate()
