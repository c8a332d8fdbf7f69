"""The web viewer: a viser server with the scene drawn by mjviser (geometry, contact points and
force arrows) and a control panel whose callbacks only call ``viewer.session``'s methods.

As in mjlab's viser play mode, each system builds its own controls: the humanoid a contact switch
per commanded body (clip / on / off), the frame slider with "start here", the reference's tracked
bodies drawn as a ghost (green points) and a live plot of the commanded against the measured
contact and force; the hand the object list, the damping slider (x1-x8), and a live plot of the
handle force and the opening. Both: pause, step, reset, speed.

Binds 127.0.0.1 unless told otherwise; a port in use is refused in one line (viser itself would
silently move to the next free port, and the printed address would then be wrong)."""

from __future__ import annotations

import logging
import socket
import threading
import time

import numpy as np

from contactmimic.errors import ConfigError
from contactmimic.viewer.session import DAMPING_RANGE, HandSession, HumanoidSession, PlaySession

log = logging.getLogger(__name__)
RENDER_DT = 1.0 / 30.0
PLOT_DT = 0.25
"""Seconds between the live plot's updates: each one sends and redraws the whole window of
``PLOT_LENGTH`` steps, which a page drawing WebGL in software (no GPU) cannot afford at 30 Hz
beside the scene without falling behind its messages."""
GHOST_RGB = (40, 200, 90)


def check_port_free(host: str, port: int) -> None:
    """One line when ``host:port`` cannot be bound (in use, or an address not of this machine)."""
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
        except OSError as err:
            raise ConfigError(
                f"play: cannot serve on {host}:{port} ({err.strerror}); pass another --port "
                "(or --port 0 for any free one)."
            ) from None


class WebViewer:
    """The viser server of one ``PlaySession``; ``run`` loops until ``stop`` (or Ctrl-C)."""

    def __init__(
        self, session: PlaySession, *, host: str = "127.0.0.1", port: int = 8080, paused: bool = False
    ) -> None:
        import viser
        from mjviser import ViserMujocoScene

        check_port_free(host, port)
        self.session = session
        self.session.paused = paused
        self.lock = threading.Lock()
        """Held by the sim loop and by every control callback: the session is not thread-safe."""
        self.server = viser.ViserServer(host=host, port=port, label="contactmimic play", verbose=False)
        self.port = self.server.get_port()
        self.host = host
        self._viser = viser
        self._scene_cls = ViserMujocoScene
        self._stop = threading.Event()
        self._dirty = True
        """Whether a control changed the session since the last redraw."""
        self._last_plot = -np.inf
        """perf_counter of the live plot's last update."""
        self._build_scene()
        self._build_controls()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    # -- the scene ----------------------------------------------------------------------------------

    def _build_scene(self) -> None:
        self.scene = self._scene_cls(self.server, self.session.env.model, num_envs=1)
        self.scene.show_contact_points = True
        self.scene.show_contact_forces = True
        self.ghost = None
        if isinstance(self.session, HumanoidSession):
            points = self.session.reference_body_pos()
            self.ghost = self.server.scene.add_point_cloud(
                "/ghost", points, colors=GHOST_RGB, point_size=0.06, point_shape="circle"
            )
        self.render()
        self._aim_camera()

    def _aim_camera(self) -> None:
        """The first view, looking at the robot's pelvis (the hand's wrist)."""
        data = self.session.render_data()
        model = self.session.env.model
        body = "pelvis" if isinstance(self.session, HumanoidSession) else "right_wrist"
        target = data.xpos[model.body(body).id] + self._offset()
        # the humanoid from its right, the hand from the front-left of the object (as eval.render)
        offset = np.array([0.6, -3.0, 0.6]) if body == "pelvis" else np.array([-0.97, -0.68, 0.55])
        self.server.initial_camera.look_at = tuple(target)
        self.server.initial_camera.position = tuple(target + offset)

    def _offset(self) -> np.ndarray:
        """(3,) where mjviser's drawing moved the world's origin (its camera tracking keeps the tracked
        body at the origin); what else is drawn in world coordinates moves with it."""
        return np.asarray(getattr(self.scene, "_scene_offset", np.zeros(3)), dtype=float)

    def render(self) -> None:
        self.scene.update_from_mjdata(self.session.render_data())
        if self.ghost is not None:
            self.ghost.points = (self.session.reference_body_pos() + self._offset()).astype(np.float32)

    # -- the controls (thin: each calls one session method under the lock) -----------------------

    def _build_controls(self) -> None:
        gui, s = self.server.gui, self.session
        tabs = gui.add_tab_group()
        with tabs.add_tab("Play"):
            self.pause = gui.add_checkbox("Pause", initial_value=self.session.paused)
            self.step_button = gui.add_button("Step")
            self.reset_button = gui.add_button("Reset")
            self.speed = gui.add_slider("Speed", min=0.125, max=2.0, step=0.125, initial_value=1.0)
            self.status = gui.add_markdown(self._status())
            self.pause.on_update(lambda _: self._locked(setattr, s, "paused", bool(self.pause.value)))
            self.step_button.on_click(lambda _: self._locked(s.step_once))
            self.reset_button.on_click(lambda _: self._locked(s.reset))
            self.speed.on_update(lambda _: self._locked(setattr, s, "speed", float(self.speed.value)))
            if isinstance(s, HumanoidSession):
                self._humanoid_controls(gui, s)
            elif isinstance(s, HandSession):
                self._hand_controls(gui, s)
        with tabs.add_tab("Plot"):
            self.plot = self._make_plot(gui)

    def _humanoid_controls(self, gui, s: HumanoidSession) -> None:
        with gui.add_folder("Contact command"):
            self.contact_switches = {}
            for body in s.commanded_bodies or s.bodies:
                group = gui.add_button_group(body, options=("clip", "on", "off"))
                group.on_click(lambda event, body=body: self._locked(s.set_contact, body, event.target.value))
                self.contact_switches[body] = group
        with gui.add_folder("Motion"):
            self.frame = gui.add_slider("Frame", min=0, max=s.num_frames - 1, step=1, initial_value=0)
            self.start_here = gui.add_button("Start here")
            self.start_here.on_click(lambda _: self._locked(s.start_here, int(self.frame.value)))

    def _hand_controls(self, gui, s: HandSession) -> None:
        from contactmimic.tasks.articulated import DEFAULT_OBJECTS

        with gui.add_folder("Object"):
            self.object = gui.add_dropdown("Object", options=tuple(DEFAULT_OBJECTS), initial_value=s.object_name)
            self.damping = gui.add_slider(
                "Damping x", min=DAMPING_RANGE[0], max=DAMPING_RANGE[1], step=0.5, initial_value=s.damping
            )
            self.object.on_update(lambda _: self._locked(self._switch_object, str(self.object.value)))
            self.damping.on_update(lambda _: self._locked(s.set_damping, float(self.damping.value)))

    def _switch_object(self, name: str) -> None:
        """Another object: a new env, and the scene drawn again from nothing (the old object's nodes go)."""
        self.session.set_object(name)
        self.server.scene.reset()
        self._build_scene()

    def _plot_keys(self) -> list[str]:
        s = self.session
        if isinstance(s, HumanoidSession):
            bodies = s.commanded_bodies or s.bodies[:1]
            return [f"{b}.{k}" for b in bodies for k in ("commanded", "measured")]
        return ["opening", "handle_force"]

    def _make_plot(self, gui):
        keys = self._plot_keys()
        series = (
            {"label": "t (s)"},
            *(
                {"label": k, "stroke": c, "width": 2}
                for k, c in zip(keys, ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e"), strict=False)
            ),
        )
        empty = tuple(np.zeros(1) for _ in range(len(keys) + 1))
        return gui.add_uplot(empty, series, title="commanded vs measured" if len(keys) else None, aspect=1.6)

    def _update_plot(self) -> None:
        keys = self._plot_keys()
        t, _ = self.session.plot_series(keys[0])
        if len(t) < 2:
            return
        self.plot.data = (t, *(self.session.plot_series(k)[1] for k in keys))

    def _status(self) -> str:
        s = self.session
        text = f"episode {s.episodes}, step {s.steps}"
        if isinstance(s, HumanoidSession):
            text += f", frame {s.frame} / {s.num_frames - 1}"
        if isinstance(s, HandSession):
            text += f", {s.object_name}, damping x{s.damping:g} = {s.part_damping():.1f}"
        return text

    def _locked(self, fn, *args):
        with self.lock:
            self._dirty = True
            return fn(*args)

    # -- the loop -----------------------------------------------------------------------------------

    def tick(self, wall_dt: float) -> None:
        """Advance the sim by ``wall_dt`` of wall time and redraw (one turn of ``run``)."""
        with self.lock:
            if self.session.advance(wall_dt) == 0 and not self._dirty:
                return  # paused (or between control steps) and nothing changed: nothing to redraw
            self._dirty = False
            self.render()
            self.status.content = self._status()
            now = time.perf_counter()
            if now - self._last_plot >= PLOT_DT or self.session.paused:
                self._last_plot = now
                self._update_plot()

    def run(self, *, seconds: float | None = None) -> None:
        """Step and draw at real time (x ``speed``) until ``stop()``, Ctrl-C or ``seconds``."""
        log.info("contactmimic play: open %s", self.url)
        start = last = time.perf_counter()
        try:
            while not self._stop.is_set() and (seconds is None or time.perf_counter() - start < seconds):
                now = time.perf_counter()
                self.tick(now - last)
                last = now
                time.sleep(max(0.0, RENDER_DT - (time.perf_counter() - now)))
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.server.stop()
