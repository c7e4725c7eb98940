"""Reading a robot file into a neutral link tree (SI units): URDF with :mod:`xml.etree`, MJCF with ``mujoco.MjSpec``.

Both readers return :class:`RawLink` s: one per URDF link / MJCF body, each with the joint that connects it to its
parent, its inertial and its *collision* geometry as primitives. A collision mesh becomes the axis-aligned bounding
box (in its link's frame) of its vertices, read with MuJoCo's mesh loader — so nothing written later refers to a mesh
file and the output loads from any directory; a mesh that cannot be read is dropped and noted.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import attrs
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation


class RobotFileError(ValueError):
    """A robot file that is not a quadruped glamdring can use: the message names the file and what is missing."""


@attrs.frozen(eq=False)
class Geom:
    """A primitive collision shape in some frame (m).

    :param kind: ``box`` (``size`` = 3 half-extents), ``sphere`` (radius), ``cylinder`` / ``capsule`` (radius,
        half-length along the local z axis).
    :param pos: centre (m). :param rot: 3×3 rotation of the shape's frame.
    """

    kind: str
    size: tuple[float, ...]
    pos: np.ndarray
    rot: np.ndarray

    def transformed(self, pos: np.ndarray, rot: np.ndarray) -> Geom:
        """The same shape expressed in a parent frame in which this frame sits at ``pos`` with rotation ``rot``."""
        return Geom(self.kind, self.size, rot @ self.pos + pos, rot @ self.rot)

    def points(self) -> np.ndarray:
        """(n, 3) points on the shape's hull extremes (box corners, sphere/cylinder/capsule axis-and-rim points)."""
        if self.kind == "box":
            hx, hy, hz = self.size
            local = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        elif self.kind == "sphere":
            r = self.size[0]
            local = np.vstack([np.eye(3) * r, -np.eye(3) * r])
        else:
            r, h = self.size[0], self.size[1]
            cap = r if self.kind == "capsule" else 0.0
            rim = [[r * math.cos(a), r * math.sin(a)] for a in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)]
            local = np.array([[x, y, s * h] for s in (-1, 1) for x, y in rim] + [[0, 0, h + cap], [0, 0, -h - cap]])
        return local @ self.rot.T + self.pos


@attrs.frozen(eq=False)
class RawLink:
    """One link as the file defines it.

    :param pos: / :param rot: the link frame's origin and rotation in the parent link's frame (zero joint angle).
    :param joint_type: ``root`` (no parent), ``free`` (floating base), ``fixed``, ``hinge``, or another movable type
        (``slide``, ``ball``, ``planar``) that a leg may not contain.
    :param axis: joint axis in the link frame (unit); :param anchor: a point of the axis in the link frame.
    :param limits: (lower, upper) in rad in the file's convention, or ``None`` (continuous / unlimited).
    :param mass: kg; :param com: centre of mass in the link frame (m); :param inertia: 3×3 about the COM, link axes.
    """

    name: str
    parent: str | None
    joint_name: str | None
    joint_type: str
    pos: np.ndarray
    rot: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    limits: tuple[float, float] | None
    effort: float | None
    velocity: float | None
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    geoms: tuple[Geom, ...]


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    vals = [float(x) for x in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.array(vals)


def _origin(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(el.get("xyz"), 3)
    rpy = _floats(el.get("rpy"), 3)
    return xyz, Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy: R = Rz(y) Ry(p) Rx(r), extrinsic x-y-z


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """3×3 rotation of a MuJoCo (w, x, y, z) quaternion."""
    return Rotation.from_quat(np.asarray(q, dtype=float), scalar_first=True).as_matrix()


def mat_to_quat(r: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of a 3×3 rotation."""
    return Rotation.from_matrix(r).as_quat(scalar_first=True)


@functools.lru_cache(maxsize=256)
def _mesh_points(path: str, scale: tuple[float, float, float]) -> np.ndarray:
    """(n, 3) vertices of a mesh file in its own frame (m, scaled), read by MuJoCo's loader (STL, OBJ, MSH)."""
    spec = mujoco.MjSpec()
    mesh = spec.add_mesh()
    mesh.name = "m"
    mesh.file = path
    mesh.scale = list(scale)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="m")
    model = spec.compile()
    a, n = int(model.mesh_vertadr[0]), int(model.mesh_vertnum[0])
    # MuJoCo re-centres the vertices on the mesh's inertial frame and moves the geom to compensate: undo that.
    return np.asarray(model.mesh_vert[a:a + n]) @ quat_to_mat(model.geom_quat[0]).T + model.geom_pos[0]


def _box_around(points: np.ndarray) -> Geom:
    lo, hi = points.min(axis=0), points.max(axis=0)
    half = np.maximum((hi - lo) / 2.0, 1e-4)
    return Geom("box", tuple(float(x) for x in half), (hi + lo) / 2.0, np.eye(3))


def _resolve_mesh(filename: str, base: Path) -> Path | None:
    if filename.startswith("package://"):
        pkg, _, rel = filename[len("package://"):].partition("/")
        for d in (base, *base.parents):
            for cand in (d / pkg / rel, d / rel if d.name == pkg else None):
                if cand is not None and cand.is_file():
                    return cand
        cand = base / rel
        return cand if cand.is_file() else None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    p = Path(filename)
    p = p if p.is_absolute() else base / p
    return p if p.is_file() else None


def _inertia_from_urdf(el: ET.Element | None) -> tuple[float, np.ndarray, np.ndarray]:
    if el is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    pos, rot = _origin(el.find("origin"))
    m_el = el.find("mass")
    mass = float(m_el.get("value", "0")) if m_el is not None else 0.0
    i_el = el.find("inertia")
    g = (lambda k: float(i_el.get(k, "0"))) if i_el is not None else (lambda k: 0.0)
    i = np.array([[g("ixx"), g("ixy"), g("ixz")], [g("ixy"), g("iyy"), g("iyz")], [g("ixz"), g("iyz"), g("izz")]])
    return mass, pos, rot @ i @ rot.T


def parse_urdf(path: Path, notes: list[str]) -> dict[str, RawLink]:
    """The links of a URDF, keyed by name (insertion order = file order). Meshes become bounding boxes (see module)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotFileError(f"{path.name}: not readable XML ({exc})") from exc
    if root.tag != "robot":
        raise RobotFileError(f"{path.name}: a URDF's root element is <robot>, found <{root.tag}>")
    base = path.parent
    links_el = {el.get("name", ""): el for el in root.findall("link")}
    joints_by_child: dict[str, ET.Element] = {}
    dangling: list[str] = []
    children_named = {c.get("link", "") for c in root.iter("child")}
    missing_roots: dict[str, list[str]] = {}
    for jel in root.findall("joint"):
        p_el = jel.find("parent")
        pn = p_el.get("link", "") if p_el is not None else ""
        if pn not in links_el and pn not in children_named:
            missing_roots.setdefault(pn, []).append(repr(jel.get("name")))
    if missing_roots:
        what = "; ".join(f"link {n!r} (the parent of joints {', '.join(js[:4])}{', ...' if len(js) > 4 else ''})"
                         for n, js in missing_roots.items())
        raise RobotFileError(f"{path.name}: no trunk: {what} does not exist in the file")
    for jel in root.findall("joint"):
        parent = jel.find("parent")
        child = jel.find("child")
        pname = parent.get("link", "") if parent is not None else ""
        cname = child.get("link", "") if child is not None else ""
        for role, name in (("parent", pname), ("child", cname)):
            if name not in links_el:
                dangling.append(f"joint {jel.get('name')!r} names {role} link {name!r}")
        joints_by_child[cname] = jel
    if dangling:
        shown = "; ".join(dangling[:6]) + (f"; and {len(dangling) - 6} more" if len(dangling) > 6 else "")
        raise RobotFileError(f"{path.name}: links that do not exist in the file: {shown}")
    out: dict[str, RawLink] = {}
    for name, el in links_el.items():
        mass, com, inertia = _inertia_from_urdf(el.find("inertial"))
        geoms: list[Geom] = []
        for col in el.findall("collision"):
            opos, orot = _origin(col.find("origin"))
            geo = col.find("geometry")
            shape = geo[0] if geo is not None and len(geo) else None
            if shape is None:
                continue
            if shape.tag == "box":
                g = Geom("box", tuple(float(x) / 2.0 for x in _floats(shape.get("size"), 3)), np.zeros(3), np.eye(3))
            elif shape.tag == "sphere":
                g = Geom("sphere", (float(shape.get("radius", "0")),), np.zeros(3), np.eye(3))
            elif shape.tag in ("cylinder", "capsule"):
                g = Geom(shape.tag, (float(shape.get("radius", "0")), float(shape.get("length", "0")) / 2.0),
                         np.zeros(3), np.eye(3))
            elif shape.tag == "mesh":
                fn = shape.get("filename", "")
                found = _resolve_mesh(fn, base)
                scale = tuple(float(x) for x in _floats(shape.get("scale"), 3, 1.0))
                if found is None:
                    notes.append(f"link {name!r}: collision mesh {fn!r} not found, dropped")
                    continue
                try:
                    pts = _mesh_points(str(found.resolve()), (scale[0], scale[1], scale[2]))
                except Exception as exc:
                    notes.append(f"link {name!r}: collision mesh {fn!r} unreadable ({exc}), dropped")
                    continue
                geoms.append(_box_around(pts @ orot.T + opos))
                continue
            else:
                notes.append(f"link {name!r}: collision <{shape.tag}> not supported, dropped")
                continue
            geoms.append(g.transformed(opos, orot))
        j = joints_by_child.get(name)
        if j is None:
            out[name] = RawLink(name, None, None, "root", np.zeros(3), np.eye(3), np.array([1.0, 0, 0]), np.zeros(3),
                                None, None, None, mass, com, inertia, tuple(geoms))
            continue
        jpos, jrot = _origin(j.find("origin"))
        jtype = j.get("type", "")
        kind = {"revolute": "hinge", "continuous": "hinge", "fixed": "fixed", "floating": "free",
                "prismatic": "slide"}.get(jtype, jtype or "unknown")
        axis_el = j.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3) if axis_el is not None else None
        axis = np.array([1.0, 0.0, 0.0]) if axis is None else axis
        norm = float(np.linalg.norm(axis))
        if kind == "hinge" and norm == 0:
            raise RobotFileError(f"{path.name}: joint {j.get('name')!r} has a zero axis")
        lim = j.find("limit")
        limits = None
        effort = velocity = None
        if lim is not None:
            e, v, lo, hi = (lim.get(k) for k in ("effort", "velocity", "lower", "upper"))
            effort = float(e) if e is not None else None
            velocity = float(v) if v is not None else None
            if jtype == "revolute" and lo is not None and hi is not None:
                limits = (float(lo), float(hi))
        parent_el = j.find("parent")
        out[name] = RawLink(name, parent_el.get("link") if parent_el is not None else None, j.get("name"), kind,
                            jpos, jrot, axis / (norm or 1.0), np.zeros(3), limits, effort, velocity, mass, com,
                            inertia, tuple(geoms))
    return out


_MJ_GEOM = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
            int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_BOX): "box"}


def parse_mjcf(path: Path, notes: list[str]) -> dict[str, RawLink]:
    """The bodies of an MJCF (compiled by MuJoCo, so defaults, classes and orientation forms are resolved).

    The floating base is the body with a free joint; it is returned as the ``root`` and bodies outside its subtree
    are ignored. A body carries at most one joint (a leg's joints on separate bodies). Geoms that collide
    (``contype`` or ``conaffinity`` ≠ 0) are the collision shapes; mesh geoms become the bounding box of their
    vertices, ellipsoids the box of their semi-axes.
    """
    try:
        model = mujoco.MjSpec.from_file(str(path)).compile()
    except Exception as exc:
        raise RobotFileError(f"{path.name}: MuJoCo cannot load it ({exc})") from exc
    free = [int(model.jnt_bodyid[j]) for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if not free:
        raise RobotFileError(f"{path.name}: no floating base (no body has a free joint), so no trunk")
    if len(free) > 1:
        names = [model.body(b).name for b in free]
        raise RobotFileError(f"{path.name}: {len(free)} bodies with a free joint ({', '.join(names)}): one trunk needed")
    trunk = free[0]
    jtypes = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
              int(mujoco.mjtJoint.mjJNT_BALL): "ball", int(mujoco.mjtJoint.mjJNT_FREE): "free"}
    out: dict[str, RawLink] = {}
    for b in range(1, model.nbody):
        anc = b
        while anc not in (0, trunk):
            anc = int(model.body_parentid[anc])
        if anc != trunk:
            continue
        name = model.body(b).name or f"body{b}"
        nj, ja = int(model.body_jntnum[b]), int(model.body_jntadr[b])
        if b != trunk and nj > 1:
            raise RobotFileError(f"{path.name}: body {name!r} has {nj} joints; glamdring reads one joint per body")
        ri = quat_to_mat(model.body_iquat[b])
        inertia = ri @ np.diag(model.body_inertia[b]) @ ri.T
        geoms: list[Geom] = []
        for g in range(model.ngeom):
            if int(model.geom_bodyid[g]) != b or not (model.geom_contype[g] or model.geom_conaffinity[g]):
                continue
            gt = int(model.geom_type[g])
            gpos, grot = np.array(model.geom_pos[g]), quat_to_mat(model.geom_quat[g])
            size = model.geom_size[g]
            if gt in _MJ_GEOM:
                n = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3}[_MJ_GEOM[gt]]
                geoms.append(Geom(_MJ_GEOM[gt], tuple(float(x) for x in size[:n]), gpos, grot))
            elif gt == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
                geoms.append(Geom("box", tuple(float(x) for x in size[:3]), gpos, grot))
            elif gt == mujoco.mjtGeom.mjGEOM_MESH:
                m = int(model.geom_dataid[g])
                a, n = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
                geoms.append(_box_around(np.asarray(model.mesh_vert[a:a + n]) @ grot.T + gpos))
            else:
                notes.append(f"body {name!r}: collision geom type {gt} not supported, dropped")
        parent = None if b == trunk else model.body(int(model.body_parentid[b])).name
        common = dict(mass=float(model.body_mass[b]), com=np.array(model.body_ipos[b]), inertia=inertia,
                      geoms=tuple(geoms))
        if b == trunk:
            out[name] = RawLink(name, None, None, "root", np.zeros(3), np.eye(3), np.array([1.0, 0, 0]), np.zeros(3),
                                None, None, None, **common)
            continue
        pos, rot = np.array(model.body_pos[b]), quat_to_mat(model.body_quat[b])
        if nj == 0:
            out[name] = RawLink(name, parent, None, "fixed", pos, rot, np.array([1.0, 0, 0]), np.zeros(3), None,
                                None, None, **common)
            continue
        limits = (float(model.jnt_range[ja][0]), float(model.jnt_range[ja][1])) if model.jnt_limited[ja] else None
        frc = model.jnt_actfrcrange[ja]
        effort = float(max(abs(frc[0]), abs(frc[1]))) if model.jnt_actfrclimited[ja] else None
        out[name] = RawLink(name, parent, model.joint(ja).name or f"joint{ja}",
                            jtypes.get(int(model.jnt_type[ja]), "unknown"), pos, rot, np.array(model.jnt_axis[ja]),
                            np.array(model.jnt_pos[ja]), limits, effort, None, **common)
    return out
