"""The CLI's error contract, swept: every command that reads a user file, given a missing, empty,
random, truncated, misnamed or wrong-kind file (or a directory), exits 2 with one line
``contactmimic: error: ...`` that names the file, shows no traceback and writes nothing."""

from __future__ import annotations

import os

import numpy as np
import pytest

from contactmimic.cli import main


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """Bad inputs by kind: path -> what it is."""
    root = tmp_path_factory.mktemp("corpus")
    rng = np.random.default_rng(0)
    good = root / "good.npz"
    np.savez(good, joint_pos=np.zeros((5, 29)), fps=np.array([50.0]))
    files = {
        "missing": root / "missing.npz",
        "empty": root / "empty.npz",
        "random": root / "random.npz",
        "truncated": root / "truncated.npz",
        "directory": root / "a_folder",
        "nan": root / "nan.npz",
        "wrong_shape": root / "shape.npz",
        "wrong_names": root / "names.npz",
        "text": root / "notes.txt",
        "inf": root / "inf.npz",
    }
    files["empty"].write_bytes(b"")
    files["random"].write_bytes(rng.bytes(4096))
    files["truncated"].write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    files["directory"].mkdir()
    np.savez(files["nan"], joint_pos=np.full((5, 36), np.nan), fps=np.array([50.0]))
    np.savez(files["inf"], joint_pos=np.where(np.arange(36) == 7, np.inf, 0.0) * np.ones((5, 1)), fps=np.array([50.0]))
    np.savez(files["wrong_shape"], joint_pos=np.zeros((5, 13)), fps=np.array([50.0]))
    np.savez(
        files["wrong_names"], joint_pos=np.zeros((5, 2)), joint_names=np.array(["knee", "elbow"]), fps=np.array([50.0])
    )
    files["text"].write_text("not a motion")
    return files


def _commands(path, out):
    """(name, argv) of every command that reads ``path``; outputs go under ``out``."""
    return [
        ("motion import", ["motion", "import", str(path), "--out", str(out / "clip.npz")]),
        ("motion view", ["motion", "view", str(path), "--out", str(out / "clip.mp4")]),
        ("object import", ["object", "import", str(path), "--handle", "handle", "--out", str(out / "object")]),
        ("dataset validate", ["dataset", "validate", str(path)]),
        ("dataset view", ["dataset", "view", str(path), "--out", str(out / "episode.mp4")]),
        ("bench act", ["bench", "act", str(path), "--out", str(out / "act"), "--steps", "1", "--eval-every", "1"]),
        ("deploy", ["deploy", str(path), "--clip", str(path)]),
        ("eval", ["eval", "--checkpoint", str(path)]),
        ("export", ["export", str(path), "--out", str(out / "policy.onnx")]),
        ("play", ["play", str(path), "--object", "drawer_wide", "--out", str(out / "play.mp4")]),
        ("train --resume", ["train", "press", "--resume", str(path), "--runs", str(out / "runs")]),
    ]


FILE_KINDS = ("missing", "empty", "random", "truncated", "directory", "text")
"""Kinds every reader must refuse; the motion importer also gets the content errors below."""
CONTENT_KINDS = ("nan", "inf", "wrong_shape", "wrong_names")


def _check(argv, path, out, capsys) -> None:
    code = main(argv)
    err = capsys.readouterr().err.strip()
    lines = err.splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1 and lines[0].startswith("contactmimic: error: "), (argv, err)
    assert "Traceback" not in err
    assert path.name in lines[0], (argv, lines[0])  # the message names the file
    assert not any(out.iterdir()), (argv, sorted(out.iterdir()))  # nothing written


@pytest.mark.parametrize("kind", FILE_KINDS)
def test_every_command_refuses_a_bad_file_in_one_line(kind, corpus, tmp_path, capsys):
    path = corpus[kind]
    for name, argv in _commands(path, tmp_path):
        if kind == "directory" and name.startswith(("object import", "dataset")):
            continue  # a folder is a valid kind of input there (a GAPartNet folder, a dataset): checked below
        _check(argv, path, tmp_path, capsys)


@pytest.mark.parametrize("kind", CONTENT_KINDS)
def test_motion_import_refuses_bad_content_in_one_line(kind, corpus, tmp_path, capsys):
    _check(["motion", "import", str(corpus[kind]), "--out", str(tmp_path / "clip.npz")], corpus[kind], tmp_path, capsys)


def test_folders_that_are_not_what_the_command_reads(corpus, tmp_path, capsys):
    folder = corpus["directory"]
    for argv in (
        ["object", "import", str(folder), "--handle", "h", "--out", str(tmp_path / "o")],
        ["dataset", "validate", str(folder)],
        ["dataset", "view", str(folder), "--out", str(tmp_path / "e.mp4")],
    ):
        _check(argv, folder, tmp_path, capsys)


def test_a_broken_dataset_info_is_one_line(tmp_path, capsys):
    root = tmp_path / "data"
    (root / "meta").mkdir(parents=True)
    (root / "meta" / "info.json").write_bytes(os.urandom(64))
    out = tmp_path / "out"
    out.mkdir()
    _check(["dataset", "view", str(root), "--out", str(out / "e.mp4")], root, out, capsys)


def test_a_repeated_flag_is_refused_in_one_line(capsys):
    """tyro keeps the last of a repeated flag; the CLI refuses the repeat instead of dropping a method."""
    assert main(["eval-contact", "--method", "a=x.pt", "--method", "b=y.pt", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--method is given more than once" in err and "--method VALUE VALUE" in err


def test_debug_shows_the_traceback(corpus, capsys):
    assert main(["motion", "import", str(corpus["random"]), "--out", "x.npz", "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("contactmimic: error: ")


def test_an_unreadable_file_is_one_line(corpus, tmp_path, capsys, monkeypatch):
    """A file the user may not read (permission denied) gets the same one-line error. As root a
    chmod does not stop reading, so there the refusal is simulated at Python's open()."""
    import builtins
    import io

    path = tmp_path / "locked.npz"
    np.savez(path, joint_pos=np.zeros((5, 29)), fps=np.array([50.0]))
    out = tmp_path / "out"
    out.mkdir()
    if os.geteuid() != 0:
        path.chmod(0)
    else:
        real_open = builtins.open

        def guarded(file, *args, **kwargs):
            if isinstance(file, (str, os.PathLike)) and os.fspath(file) == str(path):
                raise PermissionError(13, "Permission denied", str(path))
            return real_open(file, *args, **kwargs)

        monkeypatch.setattr(builtins, "open", guarded)
        monkeypatch.setattr(io, "open", guarded)
    for name, argv in _commands(path, out):
        if name in ("object import", "dataset validate", "dataset view"):
            continue  # C readers (MuJoCo's parser) or folders: not reached through open()
        _check(argv, path, out, capsys)
