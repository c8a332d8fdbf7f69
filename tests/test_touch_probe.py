"""Touch that carries pressure: the contact-patch taxel model by hand, and linear probes that read
the pressure level and the object from one frame of raw dense touch on held-out episodes."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from contactmimic.tactile.layout import RAW_MAX
from contactmimic.tactile.patch import ContactPatchModel

PITCH, SIGMA, MASS = 0.002, 0.0015, 0.2


def _pad_with_ball() -> tuple[mujoco.MjModel, mujoco.MjData, list[int]]:
    """A fixed pad with a 9 x 9 grid of taxel sites (2 mm pitch) on its top face, a 0.2 kg ball resting
    on it 1 mm off the grid's centre in x: one contact whose normal force is the ball's weight."""
    spec = mujoco.MjSpec()
    pad = spec.worldbody.add_body(name="pad")
    pad.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.005])
    for i in range(9):
        for j in range(9):
            pad.add_site(name=f"t{i * 9 + j}", pos=[(j - 4) * PITCH, (i - 4) * PITCH, 0.005])
    ball = spec.worldbody.add_body(name="ball", pos=[0.001, 0.0, 0.015])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], mass=MASS)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1500):  # settle
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return model, data, [model.site(f"t{k}").id for k in range(81)]


def test_contact_patch_spreads_the_normal_force_by_its_kernel():
    model, data, sites = _pad_with_ball()
    patch = ContactPatchModel(model, {"pad": sites}, sigma=SIGMA, pressure_scale=5e4, noise=0.0)
    pressure = patch.pressure(data)["pad"].reshape(9, 9)
    weight = MASS * 9.81
    peak = weight / (2 * math.pi * SIGMA**2)
    # centre taxel: 1 mm from the contact; its x neighbours 1 mm and 3 mm away
    assert pressure[4, 4] == pytest.approx(peak * math.exp(-(0.001**2) / (2 * SIGMA**2)), rel=0.02)
    assert pressure[4, 5] == pytest.approx(pressure[4, 4], rel=0.02)  # both 1 mm away
    assert pressure[4, 3] == pytest.approx(peak * math.exp(-(0.003**2) / (2 * SIGMA**2)), rel=0.02)
    # the kernel integrates to 1: taxels x their area sum to the normal force
    assert pressure.sum() * PITCH**2 == pytest.approx(weight, rel=0.03)
    raw = patch.raw(data)["pad"].reshape(9, 9)
    expected = np.round(RAW_MAX * (1 - np.exp(-pressure / 5e4)))
    np.testing.assert_array_equal(raw, expected)
    noisy = ContactPatchModel(model, {"pad": sites}, sigma=SIGMA, noise=6.0).raw(data, np.random.default_rng(0))["pad"]
    assert noisy.dtype == np.uint16 and 0 < np.abs(noisy.astype(float) - expected.ravel()).mean() < 10
    with pytest.raises(Exception, match="sigma"):
        ContactPatchModel(model, {"pad": sites}, sigma=0.0)


@pytest.fixture(scope="module")
def six_per_task(tmp_path_factory):
    from contactmimic.tactile.synth import SynthCfg, synth_dataset

    root = tmp_path_factory.mktemp("probe") / "six"
    synth_dataset(root, 6, SynthCfg(seconds=1.2, render=False), seed=0)
    return root


def test_dense_touch_separates_pressure_and_object_on_held_out_episodes(six_per_task):
    """The issue's sanity check: >= 95 % held-out accuracy from one frame of raw dense touch, for
    strong versus weak and for towel versus sponge (mean over three episode splits). The sparse
    42 values are measured beside it (docs/tactile.md) and not asserted: that is the question."""
    from contactmimic.tactile.touch_probe import hold_frames, probe_accuracy, probe_table

    table = probe_table(six_per_task)
    assert table["pressure/dense"]["mean"] >= 0.95, table
    assert table["object/dense"]["mean"] >= 0.95, table
    # a label the touch cannot carry: the episode's parity, at chance
    frames = hold_frames(six_per_task)
    shuffled = type(frames)(**{**frames.__dict__, "pressure": frames.episode % 2})
    assert probe_accuracy(shuffled, "pressure", "dense") < 0.75
