"""Trajectory augmentations: each changes exactly what it should, reproducibly under a seed, both as
draws and inside the tracking env (commands, object removal, stand-still, paired clips)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.motion.augment import NO_AUGMENTATION, REMOVED_OFFSET, AugmentCfg, command, draw
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.sim.backend import WorldParam
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.config import tracking_env_cfg

ONLY = dict.fromkeys(("flip", "mask", "remove", "paired", "swap", "stand_still"), 0.0)


def _cfg(**on) -> AugmentCfg:
    return AugmentCfg(**(ONLY | on))


def _draw(cfg, n=64, seed=0, active=None, has_paired=True):
    active = torch.zeros(12, 3, dtype=torch.bool) if active is None else active
    return draw(cfg, n, active, has_paired=has_paired, generator=torch.Generator().manual_seed(seed))


def test_draws_are_reproducible_under_a_seed():
    active = torch.zeros(12, 3, dtype=torch.bool)
    active[0, 0] = active[3, 0] = True
    a, b, c = (_draw(AugmentCfg(), active=active, seed=s) for s in (7, 7, 8))
    for name in ("flip", "off", "removed", "stand_still", "segment", "label_segment"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name
    assert not all(torch.equal(getattr(a, n), getattr(c, n)) for n in ("flip", "off", "removed", "stand_still"))


def test_flip_inverts_only_chosen_active_pairs():
    active = torch.zeros(12, 3, dtype=torch.bool)
    active[0, 0] = active[3, 0] = active[4, 0] = True
    d = _draw(_cfg(flip=0.5, flip_pairs=2), active=active)
    flipping = d.kinds["flip"]
    assert 0 < int(flipping.sum()) < 64
    assert (d.flip[flipping].flatten(1).sum(1) == 2).all()  # exactly flip_pairs pairs per flipping world
    assert not d.flip[~flipping].any() and not d.flip[:, ~active].any()  # never an inactive pair
    labels = torch.rand(5, 12, 3) < 0.5
    frame = torch.randint(0, 5, (64,))
    cmd = command(labels, frame, d.flip, d.off)
    assert torch.equal(cmd != labels[frame], d.flip)  # differs from the labels exactly at the flips


def test_mask_and_remove_switch_off_what_they_should():
    d = _draw(_cfg(mask=0.5))
    masked = d.kinds["mask"]
    off_parts = d.off.any(dim=1)  # (N, P)
    assert (off_parts[masked].sum(1) == 1).all() and not off_parts[~masked].any()  # one whole part per world
    assert torch.equal(d.off.all(dim=1), off_parts)  # every body on that part
    d = _draw(_cfg(remove=0.5))
    assert torch.equal(d.off.flatten(1).all(1), d.removed) and not d.off[~d.removed].any()


def test_paired_and_swap_need_a_paired_clip_and_no_augmentation_is_the_labels():
    d = _draw(_cfg(paired=1.0, swap=1.0))
    assert (d.segment == 1).all() and (d.label_segment == 0).all()
    d = _draw(_cfg(paired=1.0, swap=1.0), has_paired=False)
    assert (d.segment == 0).all() and (d.label_segment == 0).all()
    d = _draw(NO_AUGMENTATION)
    assert not d.flip.any() and not d.off.any() and not d.stand_still.any() and not d.removed.any()
    with pytest.raises(ConfigError, match="flip"):
        AugmentCfg(flip=1.5)


def _variant():
    """A stand-in paired clip: the sitting clip 2 cm to the side, no contact labels."""
    clip = sitting_clip()
    shift = np.array([0.0, 0.02, 0.0])
    return clip.with_(
        root_pos=clip.root_pos + shift,
        body_pos_w=clip.body_pos_w + shift,
        contact_labels=np.zeros_like(clip.contact_labels),
    )


def _env(augment, paired=None, n=4):
    cfg = tracking_env_cfg(sitting_clip, randomize=False, augment=augment, paired=paired)
    return ContactEnv(with_sim(cfg, num_envs=n, num_threads=1))


def test_env_object_removal_moves_the_prop_away_and_clears_the_command():
    env = _env(_cfg(remove=1.0))
    chair = env.model.body("chair").id
    pos = env.sim.get_param(WorldParam.BODY_POS)[:, chair]
    np.testing.assert_allclose(pos[:, 0] - env.model.body_pos[chair, 0], REMOVED_OFFSET)
    env.step(torch.zeros(env.num_envs, env.num_actions))
    assert not env.commands["contact"].any()
    assert (env.contact.distances.nan_to_num(1.0) >= 0.2 - 1e-6).all()  # every body beyond the sensors' 0.2 m cutoff
    env.close()
    env = _env(_cfg())  # nothing removed: the chair stays where the clip puts it
    placed = env.sim.get_param(WorldParam.BODY_POS)[:, chair]
    np.testing.assert_allclose(placed, env.model.body_pos[chair][None].repeat(4, 0))
    env.close()


def test_env_stand_still_holds_the_first_frame():
    env = _env(_cfg(stand_still=1.0))
    for _ in range(5):
        env.step(torch.zeros(env.num_envs, env.num_actions))
    assert (motion_command(env).state.local_time == 0).all()
    env.close()


def test_env_paired_clip_and_swap():
    clip, variant = sitting_clip(), _variant()
    env = _env(_cfg(paired=1.0), paired=variant)
    m = motion_command(env).state
    assert (m.offset == m.num_frames).all() and m.num_frames == clip.num_frames
    t = m.local_time
    np.testing.assert_allclose(m.root_pos[m.time].numpy(), variant.root_pos[t.numpy()], atol=1e-6)
    assert not env.commands["contact"].any()  # the variant's own labels: no contact
    env.close()
    env = _env(_cfg(swap=1.0), paired=variant)  # original keypoints, the variant's (empty) labels
    m = motion_command(env).state
    assert (m.offset == 0).all() and (m.label_offset == m.num_frames).all()
    env.close()
    env = _env(_cfg(paired=1.0, swap=1.0), paired=variant, n=8)  # variant keypoints, the original's contacts
    for _ in range(3):
        env.step(torch.zeros(env.num_envs, env.num_actions))
    m = motion_command(env).state
    expected = torch.as_tensor(clip.contact_labels)[m.local_time]
    assert torch.equal(env.commands["contact"], expected)
    env.close()


def test_env_without_augmentation_commands_the_clip_labels():
    env = _env(False)
    for _ in range(3):
        env.step(torch.zeros(env.num_envs, env.num_actions))
    m = motion_command(env).state
    assert torch.equal(env.commands["contact"], m.labels[m.time])
    env.close()


def test_env_logs_how_often_each_augmentation_was_drawn():
    env = _env(_cfg(stand_still=1.0, flip=0.5), n=8)
    logged = {}
    for _ in range(env.max_episode_length + 2):
        *_, extras = env.step(torch.zeros(env.num_envs, env.num_actions))
        logged |= {k: v for k, v in extras["log"].items() if k.startswith("Augment/")}
    assert logged["Augment/stand_still"] == 1.0 and 0.0 < logged["Augment/flip"] < 1.0
    assert logged["Augment/remove"] == 0.0
    env.close()


def test_evaluation_condition_starts_every_episode_at_the_first_frame():
    env = _env(AugmentCfg(condition="original-off"), n=8)
    assert (motion_command(env).state.local_time == 0).all() and not env.commands["contact"].any()
    env.close()
    with pytest.raises(ConfigError, match="original-on"):
        AugmentCfg(condition="original")


def test_one_part_off_clears_that_part_only_and_keeps_the_others():
    """``original-off:PART``: the clip's labels with PART's column cleared, every other pair as the clip."""
    env = _env(AugmentCfg(condition="original-off:seat"), n=4)
    m = motion_command(env).state
    seat = m.part_names.index("seat")
    for _ in range(30):
        env.step(torch.zeros(env.num_envs, env.num_actions))
        expected = m.labels[m.time].clone()
        expected[:, :, seat] = False
        assert torch.equal(env.commands["contact"], expected)
    assert m.labels[:, :, seat].any()  # the clip does put something on the seat: the test is not empty
    env.close()


def test_a_bad_part_condition_names_the_parts_and_the_forms():
    with pytest.raises(ConfigError, match=r"original-off:PART"):
        AugmentCfg(condition="original-on:seat")  # only "off" takes a part
    with pytest.raises(ConfigError, match=r"original-off:PART"):
        AugmentCfg(condition="original-off:")
    active = torch.zeros(12, 3, dtype=torch.bool)
    with pytest.raises(ConfigError, match=r"no part 'sofa'.*\['seat', 'backrest', 'legs'\]"):
        draw(
            AugmentCfg(condition="original-off:sofa"),
            2,
            active,
            has_paired=True,
            generator=torch.Generator().manual_seed(0),
            part_names=("seat", "backrest", "legs"),
        )


def test_mask_touched_draws_only_parts_the_clip_touches():
    """``mask_touched``: every masked world clears one of the touched parts (here part 2 only);
    without it all three parts are drawn."""
    active = torch.zeros(12, 3, dtype=torch.bool)
    active[0, 2] = True
    touched = _draw(_cfg(mask=1.0, mask_touched=True), active=active, n=200)
    assert touched.off[:, :, 2].all() and not touched.off[:, :, :2].any()
    anywhere = _draw(_cfg(mask=1.0), active=active, n=200)
    assert all(anywhere.off[:, 0, k].any() for k in range(3))


def test_augment_as_a_task_override_dict():
    cfg = tracking_env_cfg(sitting_clip, randomize=False, augment={"mask": 0.5, "mask_touched": True})
    assert cfg.commands["motion"].params["augment"] == AugmentCfg(mask=0.5, mask_touched=True)
    with pytest.raises(ConfigError, match="unknown fields \\['masks'\\]"):
        tracking_env_cfg(sitting_clip, randomize=False, augment={"masks": 0.5})
