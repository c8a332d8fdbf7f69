"""CONTACTMimic's contact terms and label derivation on hand-built cases, numbers worked out by hand."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from contactmimic.contact.rewards import contact_distance, label_matching
from contactmimic.errors import ConfigError
from contactmimic.motion.labels import LabelCfg, contact_distances, derive_labels, hysteresis, remove_short_runs

# two bodies (left_wrist, pelvis) x two parts (seat, backrest); the command: left_wrist on the seat
COMMAND = torch.tensor([[[True, False], [False, False]]])


def _maps(*cells):
    m = torch.zeros(1, 2, 2, dtype=torch.bool)
    for b, p in cells:
        m[0, b, p] = True
    return m


def test_label_matching_by_hand():
    assert label_matching(_maps((0, 0)), COMMAND).item() == pytest.approx(1.0)  # all commanded contacts made
    assert label_matching(_maps(), COMMAND).item() == pytest.approx(0.5)  # none made: TPR 0, TNR 1
    # the wrong part touched: TPR 0, FPR 1/3 -> (0 + 2/3) / 2
    assert label_matching(_maps((0, 1)), COMMAND).item() == pytest.approx(1 / 3)
    # the right one and an extra: TPR 1, FPR 1/3 -> (1 + 2/3) / 2
    assert label_matching(_maps((0, 0), (1, 0)), COMMAND).item() == pytest.approx(5 / 6)
    # sparse variant TPR - 0.5 FPR
    assert label_matching(_maps((0, 1)), COMMAND, sparse_lambda=0.5).item() == pytest.approx(-1 / 6)
    # no contact commanded and none made: nothing to miss, nothing wrong
    assert label_matching(_maps(), _maps()).item() == pytest.approx(1.0)


def test_label_matching_over_the_motion_pairs_prices_a_false_contact_like_a_missed_one():
    """One commanded pair among 24 (the G1's 12 bodies x a table's 2 parts): over all pairs a false
    contact costs 1/24 of what a missed one does; over the motion's, commanded and touched pairs
    both cost 0.5."""
    off, on = torch.zeros(1, 12, 2, dtype=torch.bool), torch.zeros(1, 12, 2, dtype=torch.bool)
    on[0, 0, 0] = True  # pelvis-top commanded
    touching, motion_pairs = on.clone(), on[0].clone()
    assert 1.0 - label_matching(touching, off).item() == pytest.approx(0.5 / 24, rel=1e-5)  # all pairs: a false contact
    assert 1.0 - label_matching(off, on).item() == pytest.approx(0.5)  # a missed contact
    assert 1.0 - label_matching(touching, off, pairs=motion_pairs).item() == pytest.approx(0.5)
    assert 1.0 - label_matching(off, on, pairs=motion_pairs).item() == pytest.approx(0.5)
    # a false contact on a pair outside the motion's counts too: the torso on the table while the
    # pelvis makes its commanded contact gives TPR 1, TNR 0 (its only negative is the torso's pair)
    torso_too = touching.clone()
    torso_too[0, 1, 0] = True
    assert label_matching(torso_too, on, pairs=motion_pairs).item() == pytest.approx(0.5)
    assert label_matching(torso_too, off, pairs=motion_pairs).item() == pytest.approx(0.5)  # TPR n/a: 1; TNR 0/2
    assert label_matching(torso_too, on).item() == pytest.approx(0.5 * (1 + 22 / 23))  # diluted by 22 pairs
    # no pair selected: the commanded and touched pairs only
    assert label_matching(touching, off, pairs=torch.zeros(12, 2, dtype=torch.bool)).item() == pytest.approx(0.5)
    with pytest.raises(ConfigError, match="pairs must have shape"):
        label_matching(touching, off, pairs=torch.ones(2, 2, dtype=torch.bool))


def test_contact_distance_by_hand():
    to_ref = torch.tensor([[[0.1, 1.0], [1.0, 1.0]]])
    to_part = torch.tensor([[[0.0, 0.3], [0.02, 0.5]]])  # pelvis 2 cm from the seat, not commanded
    r = contact_distance(to_ref, to_part, COMMAND, sigma=0.2, margin=0.05, penalty=1.0)
    assert r.item() == pytest.approx(math.exp(-0.01 / 0.04) - 0.03)
    far = torch.tensor([[[0.0, 0.3], [0.2, 0.5]]])
    assert contact_distance(torch.zeros(1, 2, 2), far, COMMAND).item() == pytest.approx(1.0)  # at the point


def test_hysteresis_and_minimum_duration():
    d = np.array([0.03, 0.009, 0.015, 0.019, 0.021, 0.009])
    assert hysteresis(d, 0.01, 0.02).tolist() == [False, True, True, True, False, True]
    runs = np.array([0, 0, 1, 0, 0, 0, 1, 1, 1, 1, 0, 1, 0, 0], dtype=bool)
    # the 1-frame gap at 10 closes (joining 11 to the run), then the 1-frame contact at 2 goes
    assert remove_short_runs(runs, 3).astype(int).tolist() == [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0]
    gap = np.array([1, 1, 1, 0, 1, 1, 1], dtype=bool)
    assert remove_short_runs(gap, 3).all()  # a 1-frame gap inside a contact is closed


def test_labels_from_geometry():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="seat", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.05], pos=[0, 0, 0.05])
    ball = spec.worldbody.add_body(name="hand")
    ball.add_freejoint()
    ball.add_geom(name="hand", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0])
    model = spec.compile()
    gaps = np.array([0.1, 0.05, 0.005, -0.002, 0.004, 0.015, 0.03, 0.1])
    frames = np.zeros((len(gaps), model.nq))
    frames[:, 2] = 0.1 + 0.03 + gaps
    frames[:, 3] = 1.0
    dist, points = contact_distances(model, frames, {"hand": ("hand",)}, {"seat": ("seat",)})
    np.testing.assert_allclose(dist[:, 0, 0], gaps, atol=1e-6)
    np.testing.assert_allclose(points[:, 0, 0, 2], 0.1, atol=1e-6)  # nearest point on the seat's top face
    labels = derive_labels(dist, LabelCfg(min_frames=1))
    assert labels[:, 0, 0].tolist() == [False, False, True, True, True, True, False, False]
