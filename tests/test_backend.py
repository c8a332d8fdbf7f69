"""The batched CPU backend against a plain ``mj_step`` loop over separate ``MjData``."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
import torch

from contactmimic.errors import ConfigError
from contactmimic.sim import CpuBackend, SimCfg, WorldParam
from contactmimic.tasks.press.scene import press_spec

N, DECIMATION, STEPS = 4, 5, 40


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return press_spec().compile()


def _controls(model: mujoco.MjModel, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T
    return rng.uniform(low, high, size=(STEPS, N, model.nu))


def _reference(models: list[mujoco.MjModel], controls: np.ndarray) -> dict[str, np.ndarray]:
    """The slow path: one MjData per world, mj_step in a Python loop."""
    out = {"qpos": [], "qvel": [], "sensordata": []}
    datas = []
    for m in models:
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        datas.append(d)
    for t in range(controls.shape[0]):
        for i, (m, d) in enumerate(zip(models, datas, strict=True)):
            d.ctrl[:] = controls[t, i]
            for _ in range(DECIMATION):
                mujoco.mj_step(m, d)
        out["qpos"].append(np.stack([d.qpos.copy() for d in datas]))
        out["qvel"].append(np.stack([d.qvel.copy() for d in datas]))
        out["sensordata"].append(np.stack([d.sensordata.copy() for d in datas]))
    return {k: np.stack(v) for k, v in out.items()}


def _batched(backend: CpuBackend, controls: np.ndarray) -> dict[str, np.ndarray]:
    out = {"qpos": [], "qvel": [], "sensordata": []}
    for t in range(controls.shape[0]):
        backend.ctrl[:] = torch.from_numpy(controls[t])
        diverged = backend.step()
        assert not diverged.any()
        out["qpos"].append(backend.qpos.numpy().copy())
        out["qvel"].append(backend.qvel.numpy().copy())
        out["sensordata"].append(backend.sensordata.numpy().copy())
    return {k: np.stack(v) for k, v in out.items()}


def _assert_same(a: dict, b: dict, tol: float = 1e-10) -> None:
    for key in ("qpos", "qvel", "sensordata"):
        np.testing.assert_allclose(a[key], b[key], atol=tol, rtol=0, err_msg=key)


def test_batched_matches_plain_mj_step_loop(model):
    controls = _controls(model)
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=DECIMATION, num_threads=2))
    _assert_same(_batched(backend, controls), _reference([model] * N, controls))


def test_batched_matches_with_per_world_parameters(model):
    controls = _controls(model, seed=1)
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=DECIMATION, num_threads=2))
    ids = torch.arange(N)
    damping = torch.tensor([[0.2, 0.5], [1.0, 2.0], [4.0, 0.1], [3.0, 3.0]])
    friction = torch.tensor([[0.0, 0.3], [0.1, 0.0], [0.5, 0.5], [0.2, 0.1]])
    mass = torch.tensor([[0.1], [0.5], [1.0], [2.0]])
    shoulder, elbow = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ("shoulder", "elbow"))
    dofs = torch.tensor([model.jnt_dofadr[shoulder], model.jnt_dofadr[elbow]])
    forearm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "forearm")
    pad = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "pad")
    backend.set_param(WorldParam.JOINT_DAMPING, damping, env_ids=ids, index=dofs)
    backend.set_param(WorldParam.JOINT_FRICTIONLOSS, friction, env_ids=ids, index=dofs)
    backend.set_param(WorldParam.BODY_MASS, mass, env_ids=ids, index=torch.tensor([forearm]))
    backend.set_param(
        WorldParam.GEOM_FRICTION,
        torch.tensor([[[0.3, 0.01, 0.001]]]),
        env_ids=torch.tensor([2]),
        index=torch.tensor([pad]),
    )
    models = []
    for i in range(N):
        m = copy.copy(model)
        m.dof_damping[dofs.numpy()] = damping[i].numpy()
        m.dof_frictionloss[dofs.numpy()] = friction[i].numpy()
        m.body_mass[forearm] = float(mass[i])
        if i == 2:
            m.geom_friction[pad] = [0.3, 0.01, 0.001]
        mujoco.mj_setConst(m, mujoco.MjData(m))
        models.append(m)
    # the worlds were reset before the parameters changed: restart them so both sides start alike
    backend.reset(ids, qpos=torch.from_numpy(np.tile(model.key_qpos[0], (N, 1))), qvel=torch.zeros(N, model.nv))
    reference = _reference(models, controls)
    _assert_same(_batched(backend, controls), reference)
    # and the parameters really changed the motion
    plain = _reference([model] * N, controls)
    assert np.abs(plain["qpos"] - reference["qpos"]).max() > 1e-3
    got = backend.get_param(WorldParam.JOINT_DAMPING)
    assert torch.equal(got[:, dofs], damping.double())


def test_reset_subset_leaves_other_worlds_untouched(model):
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=DECIMATION, num_threads=2))
    backend.ctrl[:] = 0.5
    for _ in range(5):
        backend.step()
    before = backend.qpos.clone()
    qpos = torch.tensor([[0.1, 0.2], [0.3, 0.4]], dtype=torch.float64)
    qvel = torch.tensor([[1.0, -1.0], [0.0, 2.0]], dtype=torch.float64)
    backend.reset(torch.tensor([1, 3]), qpos=qpos, qvel=qvel)
    assert torch.equal(backend.qpos[[0, 2]], before[[0, 2]])
    assert torch.equal(backend.qpos[[1, 3]], qpos)
    assert torch.equal(backend.qvel[[1, 3]], qvel)
    # sensors of a reset world describe its new state, as mj_forward computes them
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = qpos[1].numpy(), qvel[1].numpy()
    mujoco.mj_forward(model, d)
    np.testing.assert_allclose(backend.sensordata[3].numpy(), d.sensordata, atol=1e-9)


def test_a_reset_world_continues_as_a_fresh_mjdata(model):
    """The reset writes the defaults' state row (time 0, no warm start) instead of calling
    Batch.reset: the reset world then steps exactly as a new MjData from the same state."""
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=DECIMATION, num_threads=2))
    backend.ctrl[:] = 0.5
    for _ in range(5):
        backend.step()
    qpos, qvel = torch.tensor([[0.1, -0.2]], dtype=torch.float64), torch.tensor([[0.5, 0.0]], dtype=torch.float64)
    ctrl = torch.full((1, model.nu), 0.3, dtype=torch.float64)
    backend.reset(torch.tensor([2]), qpos=qpos, qvel=qvel, ctrl=ctrl)
    row = backend._batch.state[2].copy()
    fresh = mujoco.MjData(model)
    fresh.qpos[:], fresh.qvel[:], fresh.ctrl[:] = qpos[0].numpy(), qvel[0].numpy(), ctrl[0].numpy()
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION)
    expected = np.empty(size)
    mujoco.mj_getState(model, fresh, expected, mujoco.mjtState.mjSTATE_INTEGRATION)
    np.testing.assert_array_equal(row, expected)
    for _ in range(10):
        backend.step()
        for _ in range(DECIMATION):
            mujoco.mj_step(model, fresh)
    np.testing.assert_allclose(backend.qpos[2].numpy(), fresh.qpos, atol=1e-12, rtol=0)


def test_reset_of_a_model_with_mocap_bodies_keeps_each_worlds_default_pose():
    """With mocap bodies the defaults' state row is per world (a mocap body's default pose is its
    body_pos, which may be expanded): the reset goes through Batch.reset."""
    spec = mujoco.MjSpec.from_string("""<mujoco><worldbody>
      <body name="target" mocap="true" pos="0 0 1"><geom size="0.1" contype="0" conaffinity="0"/></body>
      <body name="ball"><freejoint/><geom size="0.1"/></body></worldbody></mujoco>""")
    mocap_model = spec.compile()
    backend = CpuBackend(mocap_model, SimCfg(num_envs=2, num_threads=1))
    backend.set_param(
        WorldParam.BODY_POS,
        torch.tensor([[[0.0, 0.0, 2.0]]], dtype=torch.float64),
        env_ids=torch.tensor([1]),
        index=torch.tensor([1]),
    )
    backend.reset(
        torch.tensor([0, 1]), qpos=backend.qpos[:2].clone(), qvel=torch.zeros(2, mocap_model.nv, dtype=torch.float64)
    )
    mocap_z = backend._batch.bind("mocap_pos")[:, 0, 2]
    assert mocap_z.tolist() == [1.0, 2.0]


def test_nan_world_is_reset_and_does_not_poison_the_batch(model):
    controls = _controls(model, seed=2)
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=DECIMATION, num_threads=2))
    reference = _reference([model] * N, controls)
    backend.qvel[2, 0] = float("nan")
    backend.ctrl[:] = torch.from_numpy(controls[0])
    diverged = backend.step()
    assert diverged.tolist() == [False, False, True, False]
    assert backend.num_diverged == 1
    assert torch.isfinite(backend.qpos).all() and torch.isfinite(backend.sensordata).all()
    healthy = [0, 1, 3]
    np.testing.assert_allclose(backend.qpos.numpy()[healthy], reference["qpos"][0][healthy], atol=1e-10, rtol=0)
    for t in range(1, 5):  # keeps stepping; the reset world stays finite
        backend.ctrl[:] = torch.from_numpy(controls[t])
        assert not backend.step().any()
    np.testing.assert_allclose(backend.qpos.numpy()[healthy], reference["qpos"][4][healthy], atol=1e-10, rtol=0)


def test_diverging_world_beyond_velocity_limit_is_reset(model):
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=1, num_threads=2, max_abs_qvel=50.0))
    backend.reset(
        torch.tensor([1]),
        qpos=torch.zeros(1, model.nq, dtype=torch.float64),
        qvel=torch.tensor([[500.0, 0.0]], dtype=torch.float64),
    )
    assert backend.step().tolist() == [False, True, False, False]
    assert backend.qvel.abs().max() < 50.0


def test_bad_backend_input_fails_clearly(model):
    backend = CpuBackend(model, SimCfg(num_envs=N, decimation=1, num_threads=1))
    with pytest.raises(ConfigError, match=r"qpos must have shape \(1, 2\)"):
        backend.reset(torch.tensor([0]), qpos=torch.zeros(1, 3), qvel=torch.zeros(1, 2))
    with pytest.raises(ConfigError, match="finite"):
        backend.reset(torch.tensor([0]), qpos=torch.full((1, 2), float("nan")), qvel=torch.zeros(1, 2))
    with pytest.raises(ConfigError, match=r"env ids must be in \[0, 4\)"):
        backend.reset(torch.tensor([7]), qpos=torch.zeros(1, 2), qvel=torch.zeros(1, 2))
    with pytest.raises(ConfigError, match="Valid world parameters: body_inertia, body_mass"):
        backend.get_param("joint_dampnig")
    with pytest.raises(ConfigError, match="num_envs must be >= 1"):
        SimCfg(num_envs=0)
    with pytest.raises(ConfigError, match=r"sim\.backend must be one of 'cpu'"):
        SimCfg(backend="gpu")


def test_refresh_sensors_describe_the_new_state(model):
    backend = CpuBackend(model, SimCfg(num_envs=2, decimation=3, num_threads=1, refresh_sensors=True))
    backend.ctrl[:] = torch.tensor([[0.4, 1.2], [-0.2, 0.6]], dtype=torch.float64)
    for _ in range(5):
        backend.step()
    for world in range(2):
        d = mujoco.MjData(model)
        d.qpos[:], d.qvel[:], d.ctrl[:] = (
            backend.qpos[world].numpy(),
            backend.qvel[world].numpy(),
            backend.ctrl[world].numpy(),
        )
        mujoco.mj_forward(model, d)
        np.testing.assert_allclose(backend.sensordata[world].numpy(), d.sensordata, atol=1e-6)


def test_add_velocity_pushes_only_the_named_worlds(model):
    backend = CpuBackend(model, SimCfg(num_envs=3, num_threads=1))
    try:
        qpos, qvel = backend.qpos.clone(), backend.qvel.clone()
        delta = torch.zeros(1, model.nv, dtype=torch.float64)
        delta[0, 0] = 0.7
        sensors = backend.sensordata.clone()
        backend.add_velocity(torch.tensor([1]), delta)
        assert torch.equal(backend.qpos, qpos)
        backend.reset(torch.tensor([2]), qpos=qpos[2:], qvel=qvel[2:])  # a reset copies the sensors again:
        assert torch.equal(backend.sensordata[1], sensors[1])  # the pushed world's are still the last step's
        torch.testing.assert_close(
            backend.qvel - qvel, torch.cat([torch.zeros(1, model.nv), delta, torch.zeros(1, model.nv)]).double()
        )
        backend.step()
        assert torch.equal(backend.qpos[0], backend.qpos[2]) and not torch.equal(backend.qpos[0], backend.qpos[1])
        with pytest.raises(ConfigError, match="shape"):
            backend.add_velocity(torch.tensor([0, 1]), delta)
    finally:
        backend.close()


def test_sensors_only_at_the_last_substep_change_nothing():
    """The default skips sensors on all but the last substep (only its sensordata is read): on the
    wipe's scene (contact sensors, geom distances, frames) the state and the sensordata equal those
    of computing sensors at every substep, bit for bit."""
    from dataclasses import replace

    from contactmimic.registry import make_env_cfg

    model = make_env_cfg("motion-wipe_whiteboard", num_envs=N).scene().model
    backends = [
        CpuBackend(
            model, replace(SimCfg(num_envs=N, num_threads=1, decimation=4, timestep=0.005), sensors_every_substep=every)
        )
        for every in (True, False)
    ]
    rng = np.random.default_rng(0)
    low, high = model.actuator_ctrlrange.T
    for b in backends:
        b.reset(
            torch.arange(N),
            qpos=torch.from_numpy(np.tile(model.key_qpos[0], (N, 1))),
            qvel=torch.zeros(N, model.nv, dtype=torch.float64),
        )
    for _ in range(30):
        ctrl = torch.from_numpy(rng.uniform(low, high, size=(N, model.nu)))
        for b in backends:
            b.ctrl[:] = ctrl
            b.step()
        assert torch.equal(backends[0].qpos, backends[1].qpos)
        assert torch.equal(backends[0].sensordata, backends[1].sensordata)
    assert backends[0].sensordata.abs().sum() > 0
