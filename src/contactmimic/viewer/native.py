"""The native viewer: MuJoCo's passive viewer (a desktop window) on a ``PlaySession``, with keys
for the controls the web viewer has as widgets.

Keys: space pause, N step, BACKSPACE reset, = / - speed; humanoid: 1 / 2 / 3 the first commanded
body's contact command clip / on / off, S start at the current frame; hand: ] / [ damping +-0.5.
"""

from __future__ import annotations

import logging
import threading
import time

from contactmimic.viewer.session import DAMPING_RANGE, HandSession, HumanoidSession, PlaySession

log = logging.getLogger(__name__)

KEY_SPACE, KEY_BACKSPACE = 32, 259


def key_action(session: PlaySession, keycode: int) -> str | None:
    """Apply the control of one key; returns what it did (None: not a key of the viewer)."""
    key = chr(keycode).upper() if 32 < keycode < 127 else keycode
    if keycode == KEY_SPACE:
        session.paused = not session.paused
        return "pause" if session.paused else "run"
    if key == "N":
        session.step_once()
        return "step"
    if keycode == KEY_BACKSPACE:
        session.reset()
        return "reset"
    if key in ("=", "-"):
        session.speed = min(4.0, session.speed * 2) if key == "=" else max(0.125, session.speed / 2)
        return f"speed {session.speed:g}"
    if isinstance(session, HumanoidSession) and (session.commanded_bodies or session.bodies):
        body = (session.commanded_bodies or session.bodies)[0]
        modes = {"1": "clip", "2": "on", "3": "off"}
        if key in modes:
            session.set_contact(body, modes[key])
            return f"{body} {modes[key]}"
        if key == "S":
            session.start_here(session.frame)
            return f"start at {session.frame}"
    if isinstance(session, HandSession) and key in ("]", "["):
        step = 0.5 if key == "]" else -0.5
        session.set_damping(min(DAMPING_RANGE[1], max(DAMPING_RANGE[0], session.damping + step)))
        return f"damping x{session.damping:g}"
    return None


def run_native(session: PlaySession) -> None:
    """Open MuJoCo's passive viewer on the session and step it at real time until the window closes."""
    import mujoco.viewer

    lock = threading.Lock()

    def on_key(keycode: int) -> None:
        with lock:
            done = key_action(session, keycode)
        if done:
            log.info("%s", done)

    data = session.render_data()
    with mujoco.viewer.launch_passive(session.env.model, data, key_callback=on_key) as viewer:
        last = time.perf_counter()
        while viewer.is_running():
            now = time.perf_counter()
            with lock:
                session.advance(now - last)
                session.render_data()
            last = now
            viewer.sync()
            time.sleep(max(0.0, 1.0 / 60.0 - (time.perf_counter() - now)))
