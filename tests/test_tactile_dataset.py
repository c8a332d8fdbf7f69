"""The LeRobotDataset v3.0 writer, reader and validator on a tiny synthetic dataset: round trip,
the published layout, every problem ``validate`` must catch, and interrupted writing."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from contactmimic.tactile.dataset import Dataset, DatasetWriter, tactile_features
from contactmimic.tactile.validate import validate

TASKS = ("Towel Strong", "Towel Weak", "Sponge Strong", "Sponge Weak")
FPS = 10


def _features():
    return tactile_features(
        state_names=[f"joint{i}" for i in range(4)],
        action_names=[f"a{i}" for i in range(4)],
        image_shape=(48, 64),
        carpet_shape=(4, 6),
        fps=FPS,
    )


def _episode(rng, t=12):
    return {
        "observation.images.egocentric": rng.integers(0, 255, (t, 48, 64, 3), dtype=np.uint8),
        "observation.images.third_person": np.full((t, 48, 64, 3), 128, dtype=np.uint8),
        "observation.tactile.left": rng.integers(0, 4096, (t, 1062), dtype=np.uint16),
        "observation.tactile.right": rng.integers(0, 4096, (t, 1062), dtype=np.uint16),
        "observation.tactile_carpet": rng.integers(0, 4096, (t, 4, 6), dtype=np.uint16),
        "observation.state": rng.standard_normal((t, 4)).astype(np.float32),
        "action": rng.standard_normal((t, 4)).astype(np.float32),
        "pressure": np.full(t, 1, dtype=np.int64),
    }


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "tiny"
    rng = np.random.default_rng(0)
    writer = DatasetWriter(root, _features(), FPS, robot_type="g1_two_hands")
    episodes = []
    for task in TASKS:
        for _ in range(2):
            frames = _episode(rng)
            writer.add_episode(frames, task)
            episodes.append(frames)
    return root, episodes


def _copy(written, tmp_path):
    root, _ = written
    shutil.copytree(root, tmp_path / "copy")
    return tmp_path / "copy"


def test_round_trip(written):
    root, episodes = written
    ds = Dataset.open(root)
    assert ds.tasks == list(TASKS) and len(ds.episodes) == 8
    for i in (0, 5):
        got = ds.episode(i)
        for key in (
            "observation.tactile.left",
            "observation.tactile_carpet",
            "observation.state",
            "action",
            "pressure",
        ):
            np.testing.assert_array_equal(got[key], episodes[i][key])
        assert got["observation.tactile.left"].dtype == np.uint16
        video = got["observation.images.third_person"]
        assert video.shape == (12, 48, 64, 3) and np.abs(video.astype(int) - 128).max() <= 3  # lossy H.264
    assert validate(root) == {"ok": True, "problems": [], "notes": []}


def test_layout_matches_lerobot_v3(written):
    root, _ = written
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == FPS and info["chunks_size"] == 1000
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    assert info["total_episodes"] == 8 and info["total_frames"] == 96 and info["total_tasks"] == 4
    assert info["splits"] == {"train": "0:8"}
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert info["features"][key]["shape"] == [1]
    ego = info["features"]["observation.images.egocentric"]
    assert ego["dtype"] == "video" and ego["shape"] == [48, 64, 3] and ego["names"] == ["height", "width", "channels"]
    assert ego["info"]["video.codec"] == "h264" and ego["info"]["video.fps"] == FPS
    assert info["features"]["observation.tactile.left"] == {"dtype": "uint16", "shape": [1062], "names": None}
    # data files: one per episode, chunk-000/file-00k, the features' columns with their arrow types
    data = pq.read_table(root / "data/chunk-000/file-003.parquet")
    assert data.schema.field("observation.tactile.left").type == pa.list_(pa.uint16(), 1062)
    assert data.schema.field("observation.tactile_carpet").type == pa.list_(pa.list_(pa.uint16(), 6), 4)
    assert data.schema.field("timestamp").type == pa.float32() and data.schema.field("index").type == pa.int64()
    assert set(data.column_names) == {k for k, f in info["features"].items() if f["dtype"] != "video"}
    assert data.column("index").to_pylist()[0] == 36 and set(data.column("episode_index").to_pylist()) == {3}
    # episode index file: the columns lerobot reads to locate each episode's rows and video segments
    episodes = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")
    expected = {
        "episode_index",
        "tasks",
        "length",
        "data/chunk_index",
        "data/file_index",
        "dataset_from_index",
        "dataset_to_index",
        "meta/episodes/chunk_index",
        "meta/episodes/file_index",
    }
    for key in ("observation.images.egocentric", "observation.images.third_person"):
        expected |= {
            f"videos/{key}/chunk_index",
            f"videos/{key}/file_index",
            f"videos/{key}/from_timestamp",
            f"videos/{key}/to_timestamp",
        }
    assert set(episodes.column_names) == expected
    assert episodes.column("tasks").to_pylist()[4] == ["Sponge Strong"]
    # tasks: the task string is the (pandas) index, task_index the column
    tasks = pq.read_table(root / "meta/tasks.parquet")
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]
    assert tasks.column("task").to_pylist() == list(TASKS)
    assert (root / "videos/observation.images.egocentric/chunk-000/file-007.mp4").is_file()
    stats = json.loads((root / "meta/stats.json").read_text())
    assert stats["observation.tactile.left"]["count"] == [96] and len(stats["observation.tactile.left"]["mean"]) == 1062
    assert np.asarray(stats["observation.images.egocentric"]["mean"]).shape == (3, 1, 1)


def test_stats_merge_exactly(written):
    root, episodes = written
    stats = json.loads((root / "meta/stats.json").read_text())
    state = np.concatenate([e["observation.state"] for e in episodes]).astype(np.float64)
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(stats["observation.state"]["std"], state.std(axis=0), atol=1e-9)


def test_validate_catches_each_problem(written, tmp_path):
    from contactmimic.video import write_mp4

    cases = {}
    root = _copy(written, tmp_path / "truncated")
    path = root / "data/chunk-000/file-001.parquet"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    cases["cannot be read"] = root
    root = _copy(written, tmp_path / "novideo")
    (root / "videos/observation.images.third_person/chunk-000/file-002.mp4").unlink()
    cases["is missing"] = root
    root = _copy(written, tmp_path / "dtype")
    path = root / "data/chunk-000/file-004.parquet"
    table = pq.read_table(path)
    column = table.column("observation.tactile.right").cast(pa.list_(pa.int32(), 1062))
    pq.write_table(
        table.set_column(table.column_names.index("observation.tactile.right"), "observation.tactile.right", column),
        path,
    )
    cases["int32>[1062], the feature says uint16"] = root
    root = _copy(written, tmp_path / "range")
    path = root / "data/chunk-000/file-005.parquet"
    table = pq.read_table(path)
    values = np.asarray(table.column("observation.tactile.left").to_pylist(), dtype=np.uint16)
    values[3, 10] = 5000
    pq.write_table(
        table.set_column(
            table.column_names.index("observation.tactile.left"),
            "observation.tactile.left",
            pa.array(values.tolist(), pa.list_(pa.uint16(), 1062)),
        ),
        path,
    )
    cases["above the 12-bit 4095"] = root
    root = _copy(written, tmp_path / "frames")
    write_mp4(
        [np.zeros((48, 64, 3), np.uint8)] * 7, root / "videos/observation.images.egocentric/chunk-000/file-006.mp4", FPS
    )
    cases["has 7 frames, the episode 12"] = root
    for message, root in cases.items():
        report = validate(root)
        assert not report["ok"] and any(message in p for p in report["problems"]), (message, report["problems"])


def test_interrupted_writing_leaves_a_valid_dataset(written, tmp_path, monkeypatch):
    import contactmimic.video as video

    root = _copy(written, tmp_path)
    writer = DatasetWriter(root, _features(), FPS)

    def crash(*args, **kwargs):
        raise KeyboardInterrupt("killed while writing a video")

    monkeypatch.setattr(video, "write_mp4", crash)
    with pytest.raises(KeyboardInterrupt):
        writer.add_episode(_episode(np.random.default_rng(1)), "Towel Strong")
    report = validate(root)
    assert report["ok"] and Dataset.open(root).info["total_episodes"] == 8
    assert any("file-008.parquet is not referenced" in n for n in report["notes"])
    monkeypatch.undo()
    assert DatasetWriter(root, _features(), FPS).add_episode(_episode(np.random.default_rng(2)), "Sponge Weak") == 8
    assert validate(root) == {"ok": True, "problems": [], "notes": []}


def test_cli_validate(written, tmp_path, capsys):
    from contactmimic.cli import main

    root = _copy(written, tmp_path)
    assert main(["dataset", "validate", str(root)]) == 0
    (root / "videos/observation.images.egocentric/chunk-000/file-000.mp4").unlink()
    capsys.readouterr()
    assert main(["dataset", "validate", str(root)]) == 1
    assert "is missing" in capsys.readouterr().out


def test_views_of_an_episode_and_the_dataset(written, tmp_path):
    from contactmimic.tactile.layout import TaxelLayout
    from contactmimic.tactile.viz import episode_video, save_frame_heatmap, summary_plot
    from contactmimic.video import count_mp4_frames

    root, episodes = written
    ds = Dataset.open(root)
    video = episode_video(ds, 3, tmp_path / "ep3.mp4")
    assert count_mp4_frames(video) == 12
    png = save_frame_heatmap(
        TaxelLayout.vendor(),
        episodes[0]["observation.tactile.left"][0],
        episodes[0]["observation.tactile.right"][0],
        episodes[0]["observation.tactile_carpet"][0],
        tmp_path / "frame.png",
    )
    assert png.stat().st_size > 1000
    curves = summary_plot(ds, tmp_path / "summary.png")
    assert set(curves) == set(TASKS) and (tmp_path / "summary.png").is_file()
    # uniform random readings: every task's mean intensity is about one half
    assert all(abs(np.mean(c) - 0.5) < 0.02 for c in curves.values())


def test_cli_view(written, tmp_path, capsys):
    import json as _json

    from contactmimic.cli import main

    root, _ = written
    assert (
        main(
            [
                "dataset",
                "view",
                str(root),
                "--episode",
                "1",
                "--out",
                str(tmp_path / "e.mp4"),
                "--summary",
                str(tmp_path / "s.png"),
            ]
        )
        == 0
    )
    out = _json.loads(capsys.readouterr().out)
    assert out["video"].endswith("e.mp4") and (tmp_path / "s.png").is_file()
    assert set(out["summary"]["intensity_by_task"]) == set(TASKS)


def test_bad_episodes_fail_clearly_and_write_nothing(tmp_path):
    from contactmimic.errors import ConfigError

    writer = DatasetWriter(tmp_path / "bad", _features(), FPS)
    frames = _episode(np.random.default_rng(3))
    for key, value, message in (
        ("observation.tactile.left", frames["observation.tactile.left"][:, :100], "shape"),
        ("observation.images.egocentric", np.zeros((12, 48, 64), np.uint8), "uint8"),
        ("observation.tactile.right", frames["observation.tactile.right"] + 4095, "0-4095"),
    ):
        with pytest.raises(ConfigError, match=message):
            writer.add_episode(frames | {key: value}, "Towel Strong")
    assert not (tmp_path / "bad" / "meta").exists()
