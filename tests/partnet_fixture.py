"""A synthetic PartNet-Mobility / GAPartNet folder (Y-up OBJ meshes, URDF, link annotations): a
cabinet with one drawer whose bar handle is its own link, fixed to the drawer, as GAPartNet has it."""

from __future__ import annotations

import json
from pathlib import Path

import trimesh

URDF = """<?xml version="1.0"?>
<robot name="synthetic_cabinet">
  <link name="base">
    <visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/body-0.obj"/></geometry></visual>
    <visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/body-1.obj"/></geometry></visual>
  </link>
  <link name="link_0">
    <visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/drawer-0.obj"/></geometry></visual>
  </link>
  <link name="link_1">
    <visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/{handle}.obj"/></geometry></visual>
  </link>
  <joint name="joint_0" type="prismatic">
    <origin xyz="0 0.25 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <child link="link_0"/><parent link="base"/>
    <limit lower="0" upper="0.35"/>
  </joint>
  <joint name="joint_1" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <child link="link_1"/><parent link="link_0"/>
  </joint>
</robot>
"""


def write_partnet_folder(folder: Path, *, handle_mesh: trimesh.Trimesh | None = None) -> Path:
    """Y-up meshes: the cabinet body (two stacked boxes) behind z = 0, the drawer front on z = 0..0.02
    in the drawer frame, a bar handle (0.14 m along x) 0.05 m in front of it."""
    objs = folder / "textured_objs"
    objs.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box((0.6, 0.25, 0.4)).apply_translation((0, 0.125, -0.2)).export(objs / "body-0.obj")
    trimesh.creation.box((0.6, 0.25, 0.4)).apply_translation((0, 0.375, -0.2)).export(objs / "body-1.obj")
    trimesh.creation.box((0.5, 0.2, 0.02)).apply_translation((0, 0, 0.01)).export(objs / "drawer-0.obj")
    bar = (
        handle_mesh
        if handle_mesh is not None
        else trimesh.creation.box((0.14, 0.024, 0.024)).apply_translation((0, 0, 0.06))
    )
    name = "handle-0"
    bar.export(objs / f"{name}.obj")
    (folder / "mobility_annotation_gapartnet.urdf").write_text(URDF.format(handle=name))
    (folder / "link_anno_gapartnet.json").write_text(
        json.dumps(
            [
                {"link_name": "base", "is_gapart": False, "category": "others", "bbox": []},
                {"link_name": "link_0", "is_gapart": True, "category": "slider_drawer", "bbox": []},
                {"link_name": "link_1", "is_gapart": True, "category": "line_fixed_handle", "bbox": []},
            ]
        )
    )
    return folder
