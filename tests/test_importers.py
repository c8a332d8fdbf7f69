"""Importers: foreign MJCF objects and GAPartNet / PartNet-Mobility folders become task objects that
settle, load in the task and open under the demo; bad input fails clearly and leaves caches intact."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
import trimesh
from tests.partnet_fixture import write_partnet_folder

from contactmimic.assets.articulated.importer import import_object
from contactmimic.assets.articulated.library import resolve_object
from contactmimic.assets.articulated.mjcf import import_mjcf
from contactmimic.assets.articulated.settle import settle_check
from contactmimic.assets.articulated.urdf import DecompositionCfg, import_partnet
from contactmimic.cli import main
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.tasks.articulated import articulated_env_cfg
from contactmimic.tasks.articulated.demo import compute_grasp, demo_trajectory
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX, articulated_spec

# A door from "another project": free base, degrees, collision classes, a floor plane, a visual
# geom, and a handle marked only by a site.
FOREIGN_DOOR = """
<mujoco model="foreign_door">
  <compiler angle="degree"/>
  <default>
    <default class="visual"><geom contype="0" conaffinity="0" group="2"/></default>
    <default class="collision"><geom contype="1" conaffinity="1" group="3"/></default>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="2 2 0.1"/>
    <body name="cabinet" pos="0.3 0 0">
      <freejoint name="root"/>
      <geom class="collision" type="box" size="0.2 0.25 0.02" pos="0 0 0.02"/>
      <geom class="collision" type="box" size="0.2 0.25 0.02" pos="0 0 0.58"/>
      <geom class="collision" type="box" size="0.2 0.02 0.28" pos="0 0.23 0.3"/>
      <geom class="collision" type="box" size="0.2 0.02 0.28" pos="0 -0.23 0.3"/>
      <geom class="collision" type="box" size="0.02 0.25 0.28" pos="0.18 0 0.3"/>
      <body name="door" pos="-0.21 0.25 0.3">
        <joint name="door_hinge" type="hinge" axis="0 0 -1" range="0 70"/>
        <geom class="collision" name="door_panel" type="box" size="0.01 0.245 0.28" pos="0 -0.25 0"/>
        <geom class="visual" type="box" size="0.011 0.2 0.2" pos="0 -0.25 0" rgba="1 0 0 1"/>
        <geom class="collision" name="post_a" type="capsule" size="0.006" fromto="-0.01 -0.4 0.06 -0.055 -0.4 0.06"/>
        <geom class="collision" name="post_b" type="capsule" size="0.006" fromto="-0.01 -0.4 -0.06 -0.055 -0.4 -0.06"/>
        <geom class="collision" name="bar" type="capsule" size="0.011" fromto="-0.055 -0.4 -0.07 -0.055 -0.4 0.07"/>
        <site name="grip" pos="-0.055 -0.4 0" size="0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

# No base at all: the drawer's body sits in the worldbody next to a separate static shell.
BASELESS_DRAWER = """
<mujoco model="baseless">
  <worldbody>
    <body name="shell" pos="0.25 0 0.3">
      <geom type="box" size="0.25 0.3 0.02" pos="0 0 -0.15"/>
    </body>
    <body name="drawer" pos="0 0 0.3">
      <joint name="slide" type="slide" axis="-1 0 0" range="0 0.4"/>
      <geom name="front" type="box" size="0.01 0.28 0.12"/>
      <geom name="tray" type="box" size="0.2 0.26 0.01" pos="0.2 0 -0.11"/>
      <geom name="bar" type="capsule" size="0.012" fromto="-0.06 -0.07 0 -0.06 0.07 0"/>
      <geom name="post0" type="capsule" size="0.007" fromto="-0.01 -0.07 0 -0.06 -0.07 0"/>
      <geom name="post1" type="capsule" size="0.007" fromto="-0.01 0.07 0 -0.06 0.07 0"/>
    </body>
  </worldbody>
</mujoco>
"""

# A heavy door on a horizontal bottom hinge: gravity beats its friction loss, so it falls open.
FALLING_DOOR = """
<mujoco model="falling">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base"><geom type="box" size="0.2 0.3 0.02" pos="0.2 0 0.02"/>
      <body name="flap" pos="0 0 0.05">
        <joint name="flap_hinge" type="hinge" axis="0 -1 0" range="0 1.5"/>
        <geom name="panel" type="box" size="0.01 0.3 0.3" pos="0 0 0.3" density="3000"/>
        <geom name="bar" type="capsule" size="0.012" fromto="-0.06 -0.1 0.5 -0.06 0.1 0.5"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _replay_opening(directory: Path) -> tuple[float, float]:
    _, spec, info = resolve_object(str(directory))
    grasp = compute_grasp(spec, info)
    demo = demo_trajectory(spec, info, grasp)
    model = articulated_spec(spec, info, grasp.mount).compile()
    joint = model.joint(OBJECT_PREFIX + info.joint)
    # only contact moves the part, checked at the reference's light damping: under the calibrated
    # nominal load an open-loop replay lags by design (see objects.py)
    model.dof_damping[model.jnt_dofadr[joint.id]] = 10.0
    data = mujoco.MjData(model)
    data.qpos[:] = grasp.qpos
    data.ctrl[:] = grasp.ctrl
    mujoco.mj_forward(model, data)
    for frame in demo.hand_qpos:
        data.ctrl[:] = frame
        for _ in range(10):
            mujoco.mj_step(model, data)
    return float(data.qpos[model.jnt_qposadr[joint.id]]), demo.opening


def test_foreign_mjcf_imports_settles_and_opens(tmp_path):
    src = tmp_path / "door.xml"
    src.write_text(FOREIGN_DOOR)
    summary = import_mjcf(src, joint="door_hinge", handle="grip", out=tmp_path / "door")
    assert summary["joint_type"] == "revolute"
    assert summary["range"] == pytest.approx([0.0, 70 * 3.141592653589793 / 180])  # degrees were read as such
    assert summary["handle_geoms"] == ["bar"]  # the small geom at the site, not the door panel
    assert "fixed the free base of body 'cabinet'" in summary["notes"]
    _, spec, info = resolve_object(str(tmp_path / "door"))
    assert settle_check(spec, info.joint, (0.0, info.demo_opening)).passed
    final, opening = _replay_opening(tmp_path / "door")
    assert final == pytest.approx(opening, rel=0.10)
    # the task loads it as --object DIR
    env = ContactEnv(with_sim(articulated_env_cfg(object=str(tmp_path / "door")), num_envs=2, num_threads=1))
    obs, reward, _, _ = env.step(torch.zeros(2, 51))
    assert torch.isfinite(reward).all() and tuple(obs["actor"].shape) == (2, 118)
    env.close()


def test_baseless_mjcf_gets_a_fixed_root(tmp_path):
    src = tmp_path / "drawer.xml"
    src.write_text(BASELESS_DRAWER)
    summary = import_mjcf(src, joint="slide", handle="bar", out=tmp_path / "drawer")
    assert any("gathered 2 top-level bodies" in n for n in summary["notes"])
    final, opening = _replay_opening(tmp_path / "drawer")
    assert final == pytest.approx(opening, rel=0.10)


FOREIGN_CABINET = """<mujoco model="cab">
  <compiler angle="radian"/>
  <default>
    <default class="vis"><geom contype="0" conaffinity="0" group="2"/></default>
    <default class="col"><geom group="3"/></default>
  </default>
  <worldbody>
    <body name="shell" pos="0 0 0.3"><geom class="col" type="box" size="0.2 0.3 0.3" pos="0.2 0 0"/></body>
    <body name="door" pos="-0.01 0.3 0.3">
      <joint name="hinge" type="hinge" axis="0 0 1" range="0 1.7"/>
      <geom class="col" type="box" size="0.01 0.3 0.3" pos="0 -0.3 0"/>
      <geom class="vis" type="box" size="0.012 0.29 0.29" pos="0 -0.3 0"/>
      <geom name="knob" class="col" type="capsule" size="0.01" fromto="-0.06 -0.5 0.1 -0.06 -0.5 -0.1"/>
      <geom class="col" type="box" size="0.025 0.005 0.005" pos="-0.035 -0.5 0.09"/>
      <geom class="col" type="box" size="0.025 0.005 0.005" pos="-0.035 -0.5 -0.09"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_top_level_part_with_default_classes_imports(tmp_path):
    """A foreign MJCF whose movable part is its own top-level body and whose geoms use default
    classes: gathering the bodies under one root keeps one copy of the classes (attaching them one
    by one repeated them, and the written file did not load)."""
    src = tmp_path / "cab.xml"
    src.write_text(FOREIGN_CABINET)
    summary = import_mjcf(src, joint=None, handle="knob", out=tmp_path / "cab")
    assert any("gathered 2 top-level bodies" in n for n in summary["notes"])
    assert summary["joint"] == "hinge" and summary["range"] == pytest.approx([0.0, 1.7])
    text = (tmp_path / "cab" / "object.xml").read_text()
    assert text.count('<default class="col"') == 1 and text.count('<default class="vis"') == 1
    _, spec, info = resolve_object(str(tmp_path / "cab"))
    assert spec.compile().njnt == 1 and info.handle_geoms == ("knob",)


def test_unstable_object_is_rejected_and_nothing_written(tmp_path):
    src = tmp_path / "falling.xml"
    src.write_text(FALLING_DOOR)
    with pytest.raises(ConfigError, match="settle check"):
        import_mjcf(src, joint="flap_hinge", handle="bar", out=tmp_path / "falling")
    assert not (tmp_path / "falling").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["falling.xml"]


def test_mjcf_import_errors_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        import_object(tmp_path / "missing.xml", joint="j", handle="h", out=tmp_path / "o")
    src = tmp_path / "door.xml"
    src.write_text(FOREIGN_DOOR)
    with pytest.raises(ConfigError, match="door_hinge"):  # the valid joints are listed
        import_mjcf(src, joint="hinge", handle="grip", out=tmp_path / "o")
    with pytest.raises(ConfigError, match="grip"):
        import_mjcf(src, joint="door_hinge", handle="gripp", out=tmp_path / "o")
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="refusing to overwrite"):
        import_mjcf(src, joint="door_hinge", handle="grip", out=tmp_path / "keep")
    assert (tmp_path / "keep" / "notes.txt").read_text() == "mine"


@pytest.fixture(scope="module")
def partnet(tmp_path_factory):
    """A synthetic GAPartNet folder imported once into a fresh cache."""
    root = tmp_path_factory.mktemp("partnet")
    folder = write_partnet_folder(root / "cabinet")
    cache = root / "cache"
    summary = import_partnet(folder, joint="joint_0", handle="link_1", out=root / "object", cache=str(cache))
    return root, folder, cache, summary


def test_partnet_folder_imports_and_opens(partnet):
    root, _, cache, summary = partnet
    assert summary["joint_type"] == "prismatic" and summary["range"] == [0.0, 0.35]
    assert summary["handle_category"] == "line_fixed_handle"
    assert summary["part_mass_kg"] > 0
    assert len(list(cache.glob("*.npz"))) == 3  # one decomposition per link with meshes
    final, opening = _replay_opening(root / "object")
    assert final == pytest.approx(opening, rel=0.10)


def test_partnet_reimport_uses_the_cache(partnet, monkeypatch):
    root, folder, cache, _ = partnet
    import coacd

    def fail(*args, **kwargs):
        raise AssertionError("CoACD ran although the cache holds every link")

    monkeypatch.setattr(coacd, "run_coacd", fail)
    again = import_partnet(folder, joint="joint_0", handle="link_1", out=root / "object_again", cache=str(cache))
    assert again["range"] == [0.0, 0.35]
    a = json.loads((root / "object" / "object.json").read_text())
    b = json.loads((root / "object_again" / "object.json").read_text())
    assert a["handle_geoms"] == b["handle_geoms"] and a["part_geoms"] == b["part_geoms"]


def test_partnet_errors_are_clear_and_leave_the_cache_intact(partnet, tmp_path):
    _, folder, cache, _ = partnet
    before = {p.name: p.read_bytes() for p in cache.iterdir()}
    with pytest.raises(ConfigError, match="neither"):
        import_object(tmp_path, joint="joint_0", handle="link_1", out=tmp_path / "o")  # a folder without URDF
    with pytest.raises(ConfigError, match="joint_0"):  # lists the movable joints there are
        import_partnet(folder, joint="joint_9", handle="link_1", out=tmp_path / "o", cache=str(cache))
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]], faces=[[0, 1, 2], [0, 2, 3]])
    bad = write_partnet_folder(tmp_path / "flat", handle_mesh=flat)
    with pytest.raises(ConfigError, match=r"link 'link_1'"):
        import_partnet(
            bad, joint="joint_0", handle="link_1", out=tmp_path / "o", cache=str(cache), cfg=DecompositionCfg()
        )
    (tmp_path / "missing").mkdir()
    write_partnet_folder(tmp_path / "missing")
    (tmp_path / "missing" / "textured_objs" / "drawer-0.obj").unlink()
    with pytest.raises(ConfigError, match=r"drawer-0\.obj"):
        import_partnet(tmp_path / "missing", joint="joint_0", handle="link_1", out=tmp_path / "o", cache=str(cache))
    after = {p.name: p.read_bytes() for p in cache.iterdir()}
    assert after.keys() >= before.keys()
    assert all(after[k] == v for k, v in before.items())  # existing entries untouched
    assert not [k for k in after if k.endswith(".tmp")]
    assert not (tmp_path / "o").exists()


def test_cli_object_import_prints_what_it_found(tmp_path, capsys):
    src = tmp_path / "door.xml"
    src.write_text(FOREIGN_DOOR)
    assert (
        main(
            ["object", "import", str(src), "--joint", "door_hinge", "--handle", "grip", "--out", str(tmp_path / "obj")]
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert report["joint_type"] == "revolute" and report["handle"] == "grip" and report["part_mass_kg"] > 0
    assert (
        main(
            [
                "object",
                "import",
                str(tmp_path / "nope.xml"),
                "--joint",
                "j",
                "--handle",
                "h",
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    assert "no such file" in capsys.readouterr().err


def test_target_joint_defaults_to_the_largest_motion(tmp_path):
    """A cabinet with a short drawer (0.1 m) and a door whose handle travels 0.4 x 1.2 rad: the door."""
    two = FOREIGN_DOOR.replace(
        '<body name="door" pos="-0.21 0.25 0.3">',
        '<body name="tray" pos="-0.1 0 0.5"><joint name="tray_slide" type="slide" axis="-1 0 0" range="0 0.1"/>'
        '<geom type="box" size="0.1 0.2 0.02"/></body>\n<body name="door" pos="-0.21 0.25 0.3">',
    )
    src = tmp_path / "two.xml"
    src.write_text(two)
    summary = import_mjcf(src, joint=None, handle="grip", out=tmp_path / "o")
    assert summary["joint"] == "door_hinge"
    assert any("largest motion range" in n for n in summary["notes"])


def test_a_joint_opening_toward_negative_angles_imports_as_the_same_motion(tmp_path):
    """The foreign door with its hinge written the other way round (axis +z, range [-70, 0] degrees,
    a common convention): accepted, with the axis reversed, and it opens exactly as the original."""
    flipped = FOREIGN_DOOR.replace('axis="0 0 -1" range="0 70"', 'axis="0 0 1" range="-70 0"')
    assert flipped != FOREIGN_DOOR
    (tmp_path / "a.xml").write_text(FOREIGN_DOOR)
    (tmp_path / "b.xml").write_text(flipped)
    original = import_mjcf(tmp_path / "a.xml", joint="door_hinge", handle="grip", out=tmp_path / "a")
    summary = import_mjcf(tmp_path / "b.xml", joint="door_hinge", handle="grip", out=tmp_path / "b")
    assert summary["range"] == pytest.approx(original["range"])
    assert any("opens toward negative values" in note for note in summary["notes"])
    final, opening = _replay_opening(tmp_path / "b")
    assert final == pytest.approx(opening, rel=0.10)
    for name in ("a", "b"):  # the handle at the same place when the door is opened by the same amount
        _, spec, info = resolve_object(str(tmp_path / name))
        model = spec.compile()
        data = mujoco.MjData(model)
        data.qpos[model.jnt_qposadr[model.joint(info.joint).id]] = 0.5
        mujoco.mj_kinematics(model, data)
        if name == "a":
            reference = data.site(info.handle_site).xpos.copy()
        else:
            np.testing.assert_allclose(data.site(info.handle_site).xpos, reference, atol=1e-6)


def test_mjcf_with_relative_assets_and_an_include_imports_self_contained(tmp_path):
    """Textures in a sibling folder, a mesh under <compiler meshdir>, the movable part in an
    <include>: every asset is copied, and the output loads after being moved elsewhere."""
    import shutil

    import trimesh
    from PIL import Image

    src = tmp_path / "src"
    for folder in ("models", "textures", "meshes"):
        (src / folder).mkdir(parents=True)
    Image.fromarray(np.full((4, 4, 3), 120, dtype=np.uint8)).save(src / "textures" / "wood.png")
    trimesh.creation.box(extents=(0.02, 0.02, 0.14)).export(src / "meshes" / "bar.obj")
    (src / "models" / "door_part.xml").write_text(
        FOREIGN_DOOR[FOREIGN_DOOR.index('<body name="door"') : FOREIGN_DOOR.index("</body>\n    </body>") + 7]
        .replace(
            '<geom class="collision" name="bar" type="capsule" size="0.011" '
            'fromto="-0.055 -0.4 -0.07 -0.055 -0.4 0.07"/>',
            '<geom class="collision" name="bar" type="mesh" mesh="bar" pos="-0.055 -0.4 0"/>',
        )
        .replace('name="door_panel" type="box"', 'name="door_panel" material="wood" type="box"')
        .join(["<mujoco>", "</mujoco>"])
    )
    main_xml = FOREIGN_DOOR.replace(
        '<compiler angle="degree"/>',
        '<compiler angle="degree" meshdir="../meshes" '
        'texturedir="../textures"/>\n  <asset><texture name="wood" type="2d" '
        'file="wood.png"/><material name="wood" texture="wood"/><mesh name="bar" '
        'file="bar.obj"/></asset>',
    )
    start, end = main_xml.index('<body name="door"'), main_xml.index("</body>\n    </body>") + 7
    main_xml = main_xml[:start] + '<include file="door_part.xml"/>\n' + main_xml[end:]  # inside the cabinet
    (src / "models" / "door.xml").write_text(main_xml)
    summary = import_mjcf(src / "models" / "door.xml", joint="door_hinge", handle="grip", out=tmp_path / "door")
    assert summary["assets"] == ["meshes/bar.obj", "textures/wood.png"]
    moved = tmp_path / "elsewhere" / "door"
    moved.parent.mkdir()
    shutil.move(tmp_path / "door", moved)
    shutil.rmtree(src)  # nothing of the source is needed any more
    model = mujoco.MjModel.from_xml_path(str(moved / "object.xml"))
    assert model.nmesh == 1 and model.ntex == 1
    _, _, info = resolve_object(str(moved))
    assert info.joint == "door_hinge" and info.handle_geoms == ("bar",)
