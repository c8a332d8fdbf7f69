"""Props: each part where its parameters put it, masses as given; the G1 contact-body map is sound."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from contactmimic.assets.g1.bodies import CONTACT_BODIES
from contactmimic.assets.g1.robot import add_g1
from contactmimic.assets.props import PropCfg, add_prop, part_geoms
from contactmimic.errors import ConfigError
from contactmimic.sim.spec import scene_spec


def _aabb(model, data, geom: str) -> tuple[np.ndarray, np.ndarray]:
    g = model.geom(geom).id
    half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ model.geom_size[g]
    return data.geom_xpos[g] - half, data.geom_xpos[g] + half


def _build(cfg: PropCfg, pos=(1.0, 2.0, 0.0)):
    spec = scene_spec(timestep=0.005)
    add_prop(spec, cfg, pos=pos)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_chair_parts_where_the_parameters_say():
    cfg = PropCfg("chair", width=0.5, depth=0.4, height=0.46, backrest_height=0.4, thickness=0.04, mass=6.0)
    model, data = _build(cfg)
    lo, hi = _aabb(model, data, "chair/seat")
    np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1], hi[2]], [0.8, 1.2, 1.75, 2.25, 0.46], atol=1e-9)
    lo, hi = _aabb(model, data, "chair/backrest")
    np.testing.assert_allclose([lo[0], hi[0], lo[2], hi[2]], [0.8, 0.84, 0.46, 0.86], atol=1e-9)  # at the back (-x)
    for leg in part_geoms(cfg)["legs"]:
        lo, hi = _aabb(model, data, leg)
        assert lo[2] == pytest.approx(0.0) and hi[2] == pytest.approx(0.42)  # floor to the seat's underside
    assert model.body("chair").mass[0] == pytest.approx(6.0)
    assert set(part_geoms(cfg)) == {"seat", "backrest", "legs"}


@pytest.mark.parametrize(("kind", "part", "top"), [("table", "top", 0.75), ("box", "box", 0.3)])
def test_table_top_and_box_heights(kind, part, top):
    model, data = _build(PropCfg(kind, height=top, width=0.6, depth=0.5))
    lo, hi = _aabb(model, data, f"{kind}/{part}")
    assert hi[2] == pytest.approx(top) and hi[0] - lo[0] == pytest.approx(0.5) and hi[1] - lo[1] == pytest.approx(0.6)


def test_whiteboard_board_faces_x_between_its_heights():
    cfg = PropCfg("whiteboard", width=1.2, height=0.8, board_height=0.9, thickness=0.03)
    model, data = _build(cfg, pos=(0, 0, 0))
    lo, hi = _aabb(model, data, "whiteboard/board")
    assert lo[2] == pytest.approx(0.8) and hi[2] == pytest.approx(1.7) and hi[0] - lo[0] == pytest.approx(0.03)
    lo, hi = _aabb(model, data, "whiteboard/frame0")
    assert lo[2] == pytest.approx(0.0) and hi[2] == pytest.approx(1.7) and lo[1] == pytest.approx(0.6)


def test_free_box_rests_on_the_floor():
    model, data = _build(PropCfg("box", height=0.3, free=True, mass=3.0), pos=(0, 0, 0.05))
    for _ in range(400):
        mujoco.mj_step(model, data)
    assert data.qpos[2] == pytest.approx(0.0, abs=2e-3)  # fell 5 cm and rests
    assert model.body("box").mass[0] == pytest.approx(3.0)


def test_free_box_rests_on_a_table_and_fixed_props_never_meet():
    """A free prop collides with the other props (the box of pick up box stays on its table; it used to
    fall through it to the floor); two fixed props, which cannot move, are still not tested against
    each other."""
    spec = scene_spec(timestep=0.005)
    add_prop(spec, PropCfg("table", height=0.5, width=0.7, depth=0.5), pos=(0.4, 0.0, 0.0))
    add_prop(spec, PropCfg("chair", name="chair"), pos=(0.8, 0.0, 0.0))  # overlaps the table, clear of the box
    add_prop(spec, PropCfg("box", height=0.22, width=0.3, depth=0.22, free=True, mass=2.0), pos=(0.3, 0.0, 0.52))
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(400):
        mujoco.mj_step(model, data)
    assert data.qpos[2] == pytest.approx(0.5, abs=3e-3)  # fell 2 cm onto the top and rests there
    geoms = {model.geom(g).name.split("/")[0] for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
    assert geoms == {"box", "table"}  # the box on the table only: no table-chair contact


def test_bad_prop_parameters_fail_clearly():
    with pytest.raises(ConfigError, match="chair"):
        PropCfg("chiar")
    with pytest.raises(ConfigError, match="width"):
        PropCfg("table", width=0.0)


def test_contact_bodies_map_to_g1_links():
    spec = scene_spec()
    add_g1(spec)
    names = {b.name for b in spec.bodies}
    assert len(CONTACT_BODIES) == 12
    links = [link for group in CONTACT_BODIES.values() for link in group]
    assert set(links) <= names and len(links) == len(set(links))  # every link exists, none in two bodies


def test_prop_origin_bottom_or_center_by_hand():
    """A 0.3 m box: with origin=bottom its geom's centre is 0.15 m above the frame, with
    origin=center at the frame (the mocap convention: the object's pose is its centroid)."""
    import mujoco

    from contactmimic.assets.props import PropCfg, add_prop
    from contactmimic.errors import ConfigError
    from contactmimic.sim.spec import scene_spec

    for origin, z in (("bottom", 0.15), ("center", 0.0)):
        spec = scene_spec()
        add_prop(spec, PropCfg("box", width=0.3, depth=0.3, height=0.3, origin=origin), pos=(0.0, 0.0, 1.0))
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        assert data.geom_xpos[model.geom("box/box").id][2] == pytest.approx(1.0 + z)
    with pytest.raises(ConfigError, match="Unknown prop origin 'top'"):
        PropCfg("box", origin="top")
