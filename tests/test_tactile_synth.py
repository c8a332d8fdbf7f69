"""The simulated visual-tactile generator: a tiny dataset of the four tasks validates, and the
pressure level shows in the touch signal (strong above weak for both objects)."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.tactile.dataset import Dataset
from contactmimic.tactile.layout import TaxelLayout
from contactmimic.tactile.synth import CARPET, SynthCfg, synth_dataset, synth_spec
from contactmimic.tactile.validate import validate


def test_scene_has_a_site_per_taxel_and_a_touch_sensor_per_carpet_cell():
    layout = TaxelLayout.vendor()
    model = synth_spec("towel").compile()  # the contact-patch model reads the taxel sites, no sensors
    assert sum(model.site(i).name.startswith("taxel:") for i in range(model.nsite)) == 2 * layout.num_taxels
    assert model.nsensor == CARPET[0] * CARPET[1]
    assert model.nflex == 1 and model.nu == 2 * 9
    sites_model = synth_spec("towel", touch_sensors=True).compile()  # the first model: a touch sensor each
    assert sites_model.nsensor == 2 * layout.num_taxels + CARPET[0] * CARPET[1]
    with pytest.raises(Exception, match="towel"):
        synth_spec("blanket")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "tiny"
    report = synth_dataset(root, 2, SynthCfg(seconds=1.2, render=False), seed=0)
    return root, report


def test_tiny_synthetic_dataset_validates(tiny):
    root, report = tiny
    assert report["episodes"] == 8 and report["frames"] == 8 * 36
    assert validate(root) == {"ok": True, "problems": [], "notes": []}
    ds = Dataset.open(root)
    assert set(ds.tasks) == {"Towel Strong", "Towel Weak", "Sponge Strong", "Sponge Weak"}
    episode = ds.episode(0)
    left = episode["observation.tactile.left"]
    assert left.shape == (36, 1062) and left.dtype == np.uint16
    assert episode["observation.state"].shape == (36, 18)
    assert episode["observation.tactile_carpet"].shape == (36, 16, 16)


def test_strong_pressure_shows_in_the_touch_signal(tiny):
    root, _ = tiny
    ds = Dataset.open(root)
    intensity: dict[str, list[float]] = {}
    for i, row in enumerate(ds.episodes):
        e = ds.episode(i, videos=False)
        hands = np.concatenate([e["observation.tactile.left"], e["observation.tactile.right"]], axis=1)
        intensity.setdefault(row["tasks"][0], []).append(float(hands.mean()))
    for obj in ("Towel", "Sponge"):
        strong, weak = np.mean(intensity[f"{obj} Strong"]), np.mean(intensity[f"{obj} Weak"])
        assert strong > 1.5 * weak > 0, (obj, intensity)


def test_rendered_episode(tmp_path):
    from contactmimic.video import RenderUnavailableError, count_mp4_frames

    try:
        report = synth_dataset(tmp_path / "r", 1, SynthCfg(seconds=0.4, render=True, width=160, height=96), seed=1)
    except RenderUnavailableError as err:
        pytest.skip(f"no offscreen GL here: {err}")
    assert report["render"] and validate(tmp_path / "r")["ok"]
    video = tmp_path / "r/videos/observation.images.egocentric/chunk-000/file-000.mp4"
    assert count_mp4_frames(video) == 12
    frames = Dataset.open(tmp_path / "r").episode(0)["observation.images.third_person"]
    assert frames.shape == (12, 96, 160, 3) and frames.std() > 5  # an image, not a blank


def test_an_interrupted_synth_continues_to_the_same_dataset(tmp_path):
    """Episode k is seeded by (seed, k): a run stopped after 3 of its 8 episodes and then run again
    with the same command gives exactly the dataset of one uninterrupted run."""
    from contactmimic.tactile.dataset import INDEX_FEATURES, DatasetWriter

    cfg = SynthCfg(seconds=0.4, render=False)
    whole = synth_dataset(tmp_path / "whole", 2, cfg, seed=3)
    first = Dataset.open(tmp_path / "whole")
    features = {k: v for k, v in first.info["features"].items() if k not in INDEX_FEATURES}
    writer = DatasetWriter(tmp_path / "cut", features, first.info["fps"])  # the state a stop after 3 leaves
    for i in range(3):
        e = first.episode(i, videos=False)
        writer.add_episode({k: v for k, v in e.items() if k in features}, first.episodes[i]["tasks"][0])
    report = synth_dataset(tmp_path / "cut", 2, cfg, seed=3)
    assert report["continued_from"] == 3 and report["episodes"] == whole["episodes"] == 8
    cut = Dataset.open(tmp_path / "cut")
    for i in range(8):
        a, b = first.episode(i, videos=False), cut.episode(i, videos=False)
        np.testing.assert_array_equal(a["observation.tactile.left"], b["observation.tactile.left"])
        np.testing.assert_array_equal(a["action"], b["action"])
    # another plan (1 per task orders the tasks differently) is refused, not mixed in
    synth_dataset(tmp_path / "other", 1, cfg, seed=3)
    with pytest.raises(Exception, match="other settings"):
        synth_dataset(tmp_path / "other", 2, cfg, seed=3)
