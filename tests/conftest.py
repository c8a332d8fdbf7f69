"""Shared fixtures: small scenes built with the project's own spec helpers."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported: it picks its GL backend then
# authored library clips shared by the xdist workers and the sweeps' worker processes (motion.clip_cache),
# kept beside pytest's own cache rather than in the user's
os.environ.setdefault("CONTACTMIMIC_CLIP_CACHE", str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "clips"))

import mujoco
import pytest

from contactmimic.contact.spec import ContactSpec, add_contact_sensors
from contactmimic.sim.spec import add_frame_sensors, scene_spec

PROBE_RADIUS = 0.03
PROBE_MASS = 0.5
PAD_TOP_Z = 0.12
BASE_TOP_Z = 0.10
PROBE_CONTACT = ContactSpec(bodies={"probe": ("probe",)}, parts={"pad": ("pad",), "base": ("base",)})


def probe_spec() -> mujoco.MjSpec:
    """Floor, a fixed block (``base`` 0.4 x 0.4 x 0.1 with a 0.1 x 0.1 x 0.02 ``pad`` on top, centred
    at the origin) and a free sphere ``probe`` (r = 3 cm, 0.5 kg) that we place by hand."""
    spec = scene_spec(timestep=0.002, name="probe")
    block = spec.worldbody.add_body(name="block", pos=[0, 0, 0])
    box = mujoco.mjtGeom.mjGEOM_BOX
    block.add_geom(name="base", type=box, size=[0.2, 0.2, 0.05], pos=[0, 0, 0.05])
    block.add_geom(name="pad", type=box, size=[0.05, 0.05, 0.01], pos=[0, 0, 0.11])
    probe = spec.worldbody.add_body(name="probe", pos=[0, 0, 0.5])
    probe.add_freejoint()
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[PROBE_RADIUS, 0, 0], mass=PROBE_MASS)
    add_frame_sensors(spec, ["probe"])
    add_contact_sensors(spec, PROBE_CONTACT)
    return spec


@pytest.fixture
def probe_model() -> mujoco.MjModel:
    return probe_spec().compile()
