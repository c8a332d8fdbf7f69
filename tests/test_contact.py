"""Contact label maps, forces and distances on hand-placed configurations, checked against
hand-computed numbers and against MuJoCo's own ``data.contact``."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from conftest import BASE_TOP_Z, PAD_TOP_Z, PROBE_CONTACT, PROBE_MASS, PROBE_RADIUS, probe_spec
from contactmimic.contact import ContactSensor, ContactSpec, add_contact_sensors
from contactmimic.errors import ConfigError
from contactmimic.sim import CpuBackend, SimCfg

PAD, BASE = 0, 1
# probe centre (x, y, z) per world: resting on the pad, hovering 2 cm above it, resting on the base
# away from the pad, resting on the floor beside the block
PLACES = [
    (0.0, 0.0, PAD_TOP_Z + PROBE_RADIUS),
    (0.0, 0.0, PAD_TOP_Z + PROBE_RADIUS + 0.02),
    (0.15, 0.0, BASE_TOP_Z + PROBE_RADIUS),
    (0.5, 0.0, PROBE_RADIUS),
]


def _qpos(places) -> torch.Tensor:
    return torch.tensor([[x, y, z, 1.0, 0.0, 0.0, 0.0] for x, y, z in places], dtype=torch.float64)


def _backend(model: mujoco.MjModel) -> CpuBackend:
    backend = CpuBackend(model, SimCfg(num_envs=len(PLACES), decimation=1, num_threads=2, refresh_sensors=True))
    backend.reset(torch.arange(len(PLACES)), qpos=_qpos(PLACES), qvel=torch.zeros(len(PLACES), model.nv))
    return backend


def _settle(backend: CpuBackend, hover_world: int, steps: int = 400) -> None:
    """Let resting probes settle under gravity; the hovering one is put back each step."""
    hover = _qpos([PLACES[hover_world]])
    for _ in range(steps):
        backend.step()
        backend.reset(torch.tensor([hover_world]), qpos=hover, qvel=torch.zeros(1, backend.model.nv))


def test_labels_forces_distances_of_hand_placed_probe(probe_model):
    backend = _backend(probe_model)
    _settle(backend, hover_world=1)
    state = ContactSensor(probe_model, PROBE_CONTACT).read(backend.sensordata)
    assert state.labels.shape == (4, 1, 2)
    assert state.labels[:, 0].tolist() == [[True, False], [False, False], [False, True], [False, False]]
    weight = PROBE_MASS * 9.81  # a resting probe presses with its weight: m g
    assert state.forces[0, 0, PAD].item() == pytest.approx(weight, rel=0.01)
    assert state.forces[2, 0, BASE].item() == pytest.approx(weight, rel=0.01)
    assert state.forces[1].abs().max() == 0 and state.forces[3].abs().max() == 0
    assert state.distances[1, 0, PAD].item() == pytest.approx(0.02, abs=1e-9)  # hovering 2 cm
    assert abs(state.distances[0, 0, PAD].item()) < 1e-3  # resting: surfaces meet (soft contact)
    # floor contact is real in MuJoCo but never counted
    floor = mujoco.mj_name2id(probe_model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    d = _data_of(probe_model, backend, 3)
    assert any(floor in (c.geom1, c.geom2) for c in d.contact[: d.ncon])


def _data_of(model: mujoco.MjModel, backend: CpuBackend, world: int) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = backend.qpos[world].numpy(), backend.qvel[world].numpy()
    mujoco.mj_forward(model, d)
    return d


def _net_force_from_data_contact(model: mujoco.MjModel, d: mujoco.MjData, geom_a: str, geom_b: str) -> float:
    """The slow path: sum the world-frame force of every data.contact between two geoms."""
    ga, gb = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in (geom_a, geom_b))
    total = np.zeros(3)
    for i in range(d.ncon):
        c = d.contact[i]
        if {c.geom1, c.geom2} == {ga, gb}:
            f6 = np.zeros(6)
            mujoco.mj_contactForce(model, d, i, f6)
            total += c.frame.reshape(3, 3).T @ f6[:3]
    return float(np.linalg.norm(total))


def test_forces_match_mujoco_data_contact(probe_model):
    backend = _backend(probe_model)
    _settle(backend, hover_world=1)
    # recompute sensors at exactly the settled state, as the reference does
    backend.reset(torch.arange(4), qpos=backend.qpos.clone(), qvel=backend.qvel.clone())
    state = ContactSensor(probe_model, PROBE_CONTACT).read(backend.sensordata)
    for world in range(4):
        d = _data_of(probe_model, backend, world)
        for part, geom in ((PAD, "pad"), (BASE, "base")):
            expected = _net_force_from_data_contact(probe_model, d, "probe", geom)
            assert state.forces[world, 0, part].item() == pytest.approx(expected, rel=1e-6, abs=1e-9)


def test_logical_body_merges_links_with_or(probe_model):
    spec = probe_spec()
    other = spec.worldbody.add_body(name="other", pos=[1.0, 1.0, 0.5])
    other.add_freejoint()
    other.add_geom(name="other", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.5)
    merged = ContactSpec(bodies={"hand": ("probe", "other")}, parts={"pad": ("pad",)})
    add_contact_sensors(spec, merged)
    model = spec.compile()
    backend = CpuBackend(model, SimCfg(num_envs=1, decimation=1, num_threads=1, refresh_sensors=True))
    qpos = torch.cat([_qpos([PLACES[3]]), _qpos([(0.0, 0.0, PAD_TOP_Z + PROBE_RADIUS)])], dim=1)
    backend.reset(torch.tensor([0]), qpos=qpos, qvel=torch.zeros(1, model.nv))
    for _ in range(300):
        backend.step()
    state = ContactSensor(model, merged).read(backend.sensordata)
    assert state.labels[0, 0, 0]  # only "other" touches the pad; the logical body does
    assert state.forces[0, 0, 0].item() == pytest.approx(0.5 * 9.81, rel=0.01)


def test_bad_names_list_the_valid_choices():
    with pytest.raises(ConfigError, match=r"Unknown robot link 'prob'\. Did you mean 'probe'\?"):
        add_contact_sensors(probe_spec(), ContactSpec(bodies={"p": ("prob",)}, parts={"pad": ("pad",)}))
    with pytest.raises(ConfigError, match=r"Unknown part geom 'pads'.*Valid part geoms: base, floor, pad, probe"):
        add_contact_sensors(probe_spec(), ContactSpec(bodies={"p": ("probe",)}, parts={"pad": ("pads",)}))
    with pytest.raises(ConfigError, match="floor contact never counts"):
        add_contact_sensors(probe_spec(), ContactSpec(bodies={"p": ("probe",)}, parts={"ground": ("floor",)}))
    with pytest.raises(ConfigError, match="self contact never counts"):
        add_contact_sensors(probe_spec(), ContactSpec(bodies={"p": ("probe",)}, parts={"me": ("probe",)}))
    with pytest.raises(ConfigError, match="Valid contact bodies: probe"):
        PROBE_CONTACT.body_index("hand")
    with pytest.raises(ConfigError, match="force_threshold must be >= 0"):
        ContactSpec(bodies={"p": ("probe",)}, parts={"pad": ("pad",)}, force_threshold=-1.0)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_numpy_and_torch_decoding_agree(dtype):
    # the sitting scene: 12 bodies x 3 parts, several links per body and geoms per part, distance
    # sensors on some parts only (the cases the reductions exist for)
    from contactmimic.motion.library.sitting import chair_scene_spec

    spec, contact = chair_scene_spec()
    model = spec.compile()
    sensor = ContactSensor(model, contact)
    assert not sensor._one_to_one
    gen = torch.Generator().manual_seed(0)
    data = torch.randn(64, model.nsensordata, generator=gen, dtype=dtype) * 2.0
    data[data.abs() < 0.5] = 0.0  # exact zeros, as for pairs out of contact
    fast, slow = sensor._read_numpy(data.numpy()), sensor._read_torch(data)
    assert torch.equal(fast.labels, slow.labels)
    torch.testing.assert_close(fast.forces, slow.forces)
    torch.testing.assert_close(fast.distances, slow.distances, equal_nan=True)
    assert fast.distances.isnan().any() and not fast.distances.isnan().all()
    assert sensor.read(data).labels.dtype == torch.bool
