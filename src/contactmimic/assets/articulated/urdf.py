"""Import a GAPartNet / PartNet-Mobility object folder: URDF + OBJ meshes (+ link annotations).

MuJoCo can read URDF, but not these folders as they come: their links carry many textured OBJ
pieces, Y-up coordinates, no inertias, no joint dynamics and non-convex meshes (MuJoCo collides
with convex hulls only, so a drawer's open box would collide as a solid block). So we parse the
URDF ourselves (joint tree, origins, axes, limits), merge each link's meshes (trimesh), split them
into convex pieces with CoACD, and build the object with ``MjSpec``; the rest is the common
normalization of ``importers.prepare_object``.

CoACD runs take seconds to minutes, so results are cached by content: the key hashes the merged
link mesh and the decomposition parameters; entries are written to a temporary file and renamed,
so an interrupted or failed import never leaves a corrupt entry. ``coacd`` is imported only inside
``decompose`` (importing it before onnxruntime crashes the process in the pinned versions).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from contactmimic.assets.articulated.normalize import geom_corners, prepare_object, write_object
from contactmimic.atomic import replacing
from contactmimic.errors import ConfigError, unknown_name
from contactmimic.sim.spec import rotation_to_quat

log = logging.getLogger(__name__)
URDF_NAMES = ("mobility_annotation_gapartnet.urdf", "mobility.urdf")
LINK_ANNOTATION = "link_anno_gapartnet.json"
DEFAULT_CACHE = Path.home() / ".cache" / "contactmimic" / "coacd"
DENSITY = 400.0
"""kg/m^3 given to imported links (PartNet-Mobility has no masses): furniture-board density."""


@dataclass(frozen=True)
class DecompositionCfg:
    """CoACD parameters (see its README); part of the cache key."""

    threshold: float = 0.08
    """Concavity threshold: lower gives more, tighter pieces."""
    max_convex_hull: int = 16
    preprocess_mode: str = "auto"
    """'auto' remeshes non-manifold input (slow, robust); 'off' trusts the input."""
    preprocess_resolution: int = 30
    seed: int = 0


@dataclass
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    lower: float | None
    upper: float | None


@dataclass
class UrdfLink:
    name: str
    meshes: list[tuple[Path, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)
    """(file, origin xyz, origin rpy, scale) of each visual mesh."""


def _floats(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    return np.array([float(v) for v in text.split()]) if text else np.array(default, dtype=float)


def _rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def find_urdf(folder: Path) -> Path:
    if not folder.is_dir():
        raise ConfigError(f"object import: no such folder {folder}.")
    for name in URDF_NAMES:
        if (folder / name).is_file():
            return folder / name
    raise ConfigError(f"object import: {folder} has neither {' nor '.join(URDF_NAMES)}.")


def parse_urdf(path: Path) -> tuple[dict[str, UrdfLink], list[UrdfJoint]]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ConfigError(f"object import: {path} is not valid XML: {err}") from err
    links = {}
    for link in root.findall("link"):
        entry = UrdfLink(link.get("name", ""))
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            origin = visual.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, (0, 0, 0))
            rpy = _floats(origin.get("rpy") if origin is not None else None, (0, 0, 0))
            scale = _floats(mesh.get("scale"), (1, 1, 1))
            entry.meshes.append((path.parent / mesh.get("filename", ""), xyz, rpy, scale))
        links[entry.name] = entry
    joints = []
    for joint in root.findall("joint"):
        origin, axis, limit = joint.find("origin"), joint.find("axis"), joint.find("limit")
        joints.append(
            UrdfJoint(
                name=joint.get("name", ""),
                type=joint.get("type", "fixed"),
                parent=joint.find("parent").get("link"),
                child=joint.find("child").get("link"),
                xyz=_floats(origin.get("xyz") if origin is not None else None, (0, 0, 0)),
                rpy=_floats(origin.get("rpy") if origin is not None else None, (0, 0, 0)),
                axis=_floats(axis.get("xyz") if axis is not None else None, (1, 0, 0)),
                lower=float(limit.get("lower")) if limit is not None and limit.get("lower") else None,
                upper=float(limit.get("upper")) if limit is not None and limit.get("upper") else None,
            )
        )
    return links, joints


def merged_link_mesh(link: UrdfLink, scale: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(V, 3) vertices and (F, 3) faces of all of a link's meshes in the link frame, or None."""
    import trimesh

    pieces = []
    for file, xyz, rpy, mesh_scale in link.meshes:
        if not file.is_file():
            raise ConfigError(f"object import: mesh {file} of link {link.name!r} is missing.")
        try:
            mesh = trimesh.load(file, force="mesh", process=False)
        except Exception as err:  # trimesh raises assorted errors on unreadable files
            raise ConfigError(f"object import: cannot read mesh {file} of link {link.name!r}: {err}") from err
        vertices = np.asarray(mesh.vertices, dtype=float) * mesh_scale
        pieces.append((vertices @ _rpy_to_matrix(rpy).T + xyz, np.asarray(mesh.faces, dtype=np.int64)))
    if not pieces:
        return None
    offset, verts, faces = 0, [], []
    for v, f in pieces:
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(verts) * scale, np.concatenate(faces)


def _check_decomposable(vertices: np.ndarray, faces: np.ndarray, what: str) -> None:
    """CoACD aborts the process on empty input and returns empty hulls on flat input: refuse both."""
    if len(vertices) < 4 or len(faces) < 4:
        raise ConfigError(
            f"object import: the mesh of {what} has {len(vertices)} vertices and {len(faces)} faces; "
            "CoACD needs a closed surface (at least a tetrahedron)."
        )
    if not np.isfinite(vertices).all():
        raise ConfigError(f"object import: the mesh of {what} has non-finite vertices.")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ConfigError(f"object import: the mesh of {what} has faces that index missing vertices.")
    extent = np.ptp(vertices, axis=0)
    if extent.min() < 1e-6:
        raise ConfigError(
            f"object import: the mesh of {what} is flat (extent {extent.round(6).tolist()} m); "
            "it has no volume to decompose."
        )


def _cache_key(vertices: np.ndarray, faces: np.ndarray, cfg: DecompositionCfg) -> str:
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    digest.update(json.dumps(asdict(cfg), sort_keys=True).encode())
    return digest.hexdigest()


def _read_cache(path: Path) -> list[tuple[np.ndarray, np.ndarray]] | None:
    try:
        with np.load(path) as data:
            count = int(data["count"])
            return [(data[f"v{i}"], data[f"f{i}"]) for i in range(count)]
    except Exception as err:  # a corrupt or foreign file: recompute and replace it
        log.warning("ignoring unreadable cache entry %s: %s", path, err)
        return None


def _write_cache(path: Path, hulls: list[tuple[np.ndarray, np.ndarray]]) -> None:
    arrays = {"count": np.array(len(hulls))}
    for i, (v, fc) in enumerate(hulls):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, fc
    with replacing(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def _import_onnxruntime_first() -> None:
    """coacd 1.0.14 loaded before onnxruntime 1.32 makes onnxruntime's import crash the process;
    the other order is safe, so load onnxruntime (when installed) before coacd."""
    if importlib.util.find_spec("onnxruntime") is not None:
        import onnxruntime  # noqa: F401


def decompose(
    vertices: np.ndarray, faces: np.ndarray, *, what: str, cache: Path | None, cfg: DecompositionCfg | None = None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex pieces (vertices, faces) of a mesh, from the cache when it has them."""
    cfg = cfg or DecompositionCfg()
    _check_decomposable(vertices, faces, what)
    entry = None
    if cache is not None:
        entry = cache / f"{_cache_key(vertices, faces, cfg)}.npz"
        if entry.is_file():
            hulls = _read_cache(entry)
            if hulls is not None:
                return hulls
    _import_onnxruntime_first()
    import coacd  # lazily: see the module docstring

    coacd.set_log_level("error")
    try:
        parts = coacd.run_coacd(
            coacd.Mesh(vertices, faces),
            threshold=cfg.threshold,
            max_convex_hull=cfg.max_convex_hull,
            preprocess_mode=cfg.preprocess_mode,
            preprocess_resolution=cfg.preprocess_resolution,
            seed=cfg.seed,
        )
    except Exception as err:  # CoACD raises RuntimeError (and others) on meshes it cannot handle
        raise ConfigError(f"object import: CoACD could not decompose the mesh of {what}: {err}") from err
    hulls = [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]
    hulls = [(v, f) for v, f in hulls if len(v) >= 4 and len(f) >= 4 and np.ptp(v, axis=0).min() > 1e-6]
    if not hulls:
        raise ConfigError(f"object import: CoACD found no convex piece with volume in the mesh of {what}.")
    if entry is not None:
        _write_cache(entry, hulls)
    return hulls


def build_spec(
    folder: Path,
    *,
    up: str = "y",
    scale: float = 1.0,
    cache: Path | None = DEFAULT_CACHE,
    cfg: DecompositionCfg | None = None,
) -> tuple[mujoco.MjSpec, list[UrdfJoint], dict[str, str]]:
    """The object as an MjSpec (bodies named by link), its URDF joints and each link's annotation."""
    if up not in ("y", "z"):
        raise ConfigError(f"object import: up must be 'y' (PartNet-Mobility) or 'z', got {up!r}.")
    urdf = find_urdf(folder)
    links, joints = parse_urdf(urdf)
    annotations = {}
    anno = folder / LINK_ANNOTATION
    if anno.is_file():
        for item in json.loads(anno.read_text()):
            annotations[item.get("link_name", "")] = item.get("category", "") if item.get("is_gapart") else ""
    children = {j.child for j in joints}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ConfigError(f"object import: {urdf.name} must have exactly one root link, found {roots}.")
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = folder.name
    up_rot = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]) if up == "y" else np.eye(3)
    root_body = spec.worldbody.add_body(name=roots[0], quat=rotation_to_quat(up_rot))
    bodies = {roots[0]: root_body}
    pending = list(joints)
    while pending:
        progressed = False
        for joint in list(pending):
            if joint.parent not in bodies:
                continue
            body = bodies[joint.parent].add_body(
                name=joint.child, pos=(joint.xyz * scale).tolist(), quat=rotation_to_quat(_rpy_to_matrix(joint.rpy))
            )
            axis = joint.axis / max(np.linalg.norm(joint.axis), 1e-12)
            if joint.type in ("revolute", "continuous", "prismatic"):
                kind = mujoco.mjtJoint.mjJNT_SLIDE if joint.type == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE
                kwargs = {}
                if joint.type != "continuous" and joint.lower is not None and joint.upper is not None:
                    unit = scale if joint.type == "prismatic" else 1.0
                    kwargs = {"range": [joint.lower * unit, joint.upper * unit], "limited": True}
                body.add_joint(name=joint.name, type=kind, axis=axis.tolist(), **kwargs)
            elif joint.type != "fixed":
                raise ConfigError(f"object import: joint {joint.name!r} has unsupported type {joint.type!r}.")
            bodies[joint.child] = body
            pending.remove(joint)
            progressed = True
        if not progressed:
            raise ConfigError(
                f"object import: joints {[j.name for j in pending]} hang from links that are not connected to the root."
            )
    for name, link in links.items():
        merged = merged_link_mesh(link, scale)
        if merged is None:
            continue
        hulls = decompose(*merged, what=f"link {name!r}", cache=cache, cfg=cfg)
        for i, (v, f) in enumerate(hulls):
            mesh_name = f"{name}_hull{i}"
            spec.add_mesh(name=mesh_name, uservert=v.flatten().tolist(), userface=f.flatten().tolist())
            bodies[name].add_geom(
                name=mesh_name,
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=mesh_name,
                density=DENSITY,
                rgba=[0.7, 0.6, 0.5, 1.0],
            )
    # stand the object on the floor
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    if model.ngeom:
        lowest = min(float(geom_corners(model, data, g)[:, 2].min()) for g in range(model.ngeom))
        root_body.pos = [0.0, 0.0, -lowest]
    return spec, joints, annotations


def import_partnet(
    folder: str | Path,
    *,
    joint: str | None,
    handle: str,
    out: str | Path,
    cache: str | None = None,
    up: str = "y",
    scale: float = 1.0,
    cfg: DecompositionCfg | None = None,
) -> dict:
    """Import a GAPartNet / PartNet-Mobility folder; ``handle`` is a link name. Returns the summary."""
    folder = Path(folder)
    urdf = find_urdf(folder)
    links, joints = parse_urdf(urdf)
    movable = [j.name for j in joints if j.type in ("revolute", "continuous", "prismatic")]
    if joint is not None and joint not in movable:  # None: prepare_object picks the largest motion
        raise unknown_name(f"movable joint in {urdf.name}", joint, movable)
    if handle not in links:
        raise unknown_name(f"handle link in {urdf.name}", handle, list(links))
    spec, _, annotations = build_spec(
        folder, up=up, scale=scale, cache=Path(cache) if cache else DEFAULT_CACHE, cfg=cfg
    )
    spec, info, summary = prepare_object(spec, name=Path(out).name, joint=joint, handle=handle)
    summary["out"] = str(write_object(spec, info, out))
    summary["source"] = urdf.name
    summary["handle_category"] = annotations.get(handle) or None
    return summary
