"""CLI commands of the viewer: ``play`` (a policy live in a browser or MuJoCo's window, or one
episode to mp4) and ``policies`` (the shipped ones)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import tyro

from contactmimic.errors import ConfigError

VIEWERS = ("auto", "web", "native")


@dataclass(frozen=True)
class Play:
    """Play a trained policy live: in a browser (viser; --viewer web) or MuJoCo's window (--viewer native),
    chosen by whether a display is present; or render one episode to mp4 with --out FILE.mp4."""

    policy: tyro.conf.Positional[str]
    """A shipped policy's name (`contactmimic policies`), a checkpoint (.pt) or an exported .onnx."""
    viewer: str = "auto"
    """'auto' (native when a display is present, else web), 'web' or 'native'."""
    host: str = "127.0.0.1"
    """Address the web viewer binds (0.0.0.0 exposes it to the network)."""
    port: int = 8080
    """Port of the web viewer (0: any free one)."""
    object: str | None = None
    """Hand policies: the object to open (default: the one it was trained on)."""
    damping: float = 1.0
    """Hand policies: the part's damping, x nominal (1-8)."""
    out: str | None = None
    """Render one episode to this .mp4 instead of opening a viewer."""
    paused: bool = False
    """Web viewer: open paused (untick Pause to run, or press Step); the page is then cheap to load."""
    seconds: float | None = None
    """Stop the viewer after this many seconds (default: until Ctrl-C or the window closes)."""
    num_threads: int = 1


def choose_viewer(viewer: str) -> str:
    """mjlab's rule: the native viewer when a display is present, the web viewer otherwise."""
    if viewer not in VIEWERS:
        raise ConfigError(f"play: --viewer must be one of {list(VIEWERS)}, got {viewer!r}.")
    if viewer != "auto":
        return viewer
    return "native" if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") else "web"


def run_play(cmd: Play, ctx) -> int:
    from contactmimic.viewer.policy import load_policy
    from contactmimic.viewer.session import make_session

    viewer = choose_viewer(cmd.viewer)
    if cmd.out is None and viewer == "web":
        from contactmimic.viewer.web import check_port_free

        check_port_free(cmd.host, cmd.port)  # before minutes of loading, not after
    policy = load_policy(cmd.policy)
    session = make_session(policy, object_name=cmd.object, damping=cmd.damping, num_threads=cmd.num_threads)
    try:
        if cmd.out is not None:
            from contactmimic.viewer.record import record_episode

            frames = record_episode(session, cmd.out)
            print(json.dumps({"video": cmd.out, "frames": frames, "task": policy.task}))
        elif viewer == "web":
            from contactmimic.viewer.web import WebViewer

            web = WebViewer(session, host=cmd.host, port=cmd.port, paused=cmd.paused)
            print(f"contactmimic play: {policy.task} at {web.url} (Ctrl-C stops)", flush=True)
            web.run(seconds=cmd.seconds)
        else:
            from contactmimic.viewer.native import run_native

            run_native(session)
    finally:
        session.close()
    return 0


@dataclass(frozen=True)
class Policies:
    """List the policies shipped in the package (play, deploy and the evaluation take them by name):
    a table of each one's task, budget, size and recorded figures."""

    json: bool = False
    """Print every policy's whole record (training command, config, candidates, figures) as JSON."""


def run_policies(cmd: Policies, ctx) -> int:
    from contactmimic.policies import shipped_policies, shipped_record
    from contactmimic.policies.listing import policy_row, policy_table

    shipped = shipped_policies()
    if cmd.json:
        rows = {
            name: {"file": str(path), "bytes": path.stat().st_size, **shipped_record(name)}
            for name, path in shipped.items()
        }
        print(json.dumps(rows, indent=1))
        return 0
    print(policy_table([policy_row(name, path, shipped_record(name)) for name, path in shipped.items()]))
    print(
        "\nFigures: each record's kicked-start protocol (16 episodes per condition, or 64 where its record's protocol "
        "says so; original keypoints). "
        "`contactmimic policies --json` prints the records whole."
    )
    return 0
