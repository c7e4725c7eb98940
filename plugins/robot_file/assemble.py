"""From a robot file's parsed link tree (:mod:`glamdring_robot_file._parse`) to a quadruped's trunk and four legs.

:func:`assemble` finds the trunk, the four leg chains, each leg's thigh, calf and foot, the joint types and axes, as
:mod:`glamdring_robot_file.quadruped` describes, and returns them (:class:`Assembled`) in the trunk frame at zero
joint angles and glamdring's joint convention; :meth:`glamdring_robot_file.quadruped.ImportedQuadruped.load` makes
the robot of them. A file that is not such a quadruped raises :class:`~glamdring_robot_file._parse.RobotFileError`
naming the file and what is missing or found.
"""

from __future__ import annotations

import fnmatch
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import attrs
import numpy as np

from glamdring_robot_file._parse import Geom, RawLink, RobotFileError
from glamdring_robot_file.links import Inertial, JointInfo, Leg, capsule, physical_inertia
from glamdring_robot_quadruped.constants import DEFAULT_JOINT_LIMITS, JOINT_TYPES, LEGS, LINK_RADIUS

#: Default (thigh, calf) naming patterns, tried in order (``fnmatch``, case-insensitive); the last is glamdring's own.
DEFAULT_NAMING: tuple[tuple[str, str], ...] = (("*_thigh", "*_calf"), ("*_upper", "*_lower"), ("thigh_*", "shank_*"),
                                              ("*_thigh", "*_shank"))
#: Foot link name patterns preferred among the links fixed to the calf.
FOOT_PATTERNS: tuple[str, ...] = ("*toe*", "*foot*")
#: Foot sphere radius (m) where the file has none: glamdring's foot (:data:`glamdring_robot_quadruped.constants.FOOT_RADIUS`).
DEFAULT_FOOT_RADIUS: float = 0.02
#: Largest angle (deg) between a joint axis and its expected ±x / ±y direction in the trunk frame.
AXIS_TOLERANCE_DEG: float = 20.0
#: Expected axis direction per joint type in the trunk frame (glamdring's convention).
EXPECTED_AXES: dict[str, np.ndarray] = {"hip_roll": np.array([1.0, 0.0, 0.0]), "hip_pitch": np.array([0.0, 1.0, 0.0]),
                                        "knee": np.array([0.0, 1.0, 0.0])}


def _err(path: Path, msg: str) -> RobotFileError:
    return RobotFileError(f"{path.name}: {msg}")


@attrs.frozen(eq=False)
class Assembled:
    """What :func:`assemble` finds: the robot's name, the trunk's link name in the file, the trunk inertial (links
    fixed to it merged) and collision shapes, and the legs FL, FR, RL, RR (trunk frame at zero angles, SI units)."""

    name: str
    trunk_link: str
    trunk: Inertial
    trunk_geoms: tuple[Geom, ...]
    legs: tuple[Leg, Leg, Leg, Leg]


def _match(name: str, pattern: str) -> bool:
    return fnmatch.fnmatchcase(name.lower(), pattern.lower())


def assemble(path: Path, kind: str, links: dict[str, RawLink], notes: list[str], thigh: str | Sequence[str] | None,
             calf: str | Sequence[str] | None, joint_types: Mapping[str, str | Sequence[str]] | None) -> Assembled:
    """The trunk and legs of the ``kind`` (``"urdf"`` / ``"mjcf"``) file at ``path`` from its parsed ``links``;
    what is dropped or defaulted is appended to ``notes``. ``thigh``, ``calf``, ``joint_types``: as
    :meth:`glamdring_robot_file.quadruped.ImportedQuadruped.load`."""
    children: dict[str, list[str]] = {}
    for ln in links.values():
        if ln.parent is not None:
            children.setdefault(ln.parent, []).append(ln.name)
    roots = [ln.name for ln in links.values() if ln.parent is None]
    if not roots:
        raise _err(path, "no root link (the joints form a cycle), so no trunk")
    if len(roots) > 1:
        raise _err(path, f"{len(roots)} root links ({', '.join(roots[:8])}); a robot has one trunk")
    trunk_name = roots[0]
    if trunk_name.lower() == "world":
        kids = children.get(trunk_name, [])
        floating = [c for c in kids if links[c].joint_type == "free"]
        if not floating:
            how = ", ".join(f"{links[c].joint_name!r} ({links[c].joint_type})" for c in kids) or "nothing"
            raise _err(path, f"no floating base: the root link 'world' holds {how}, which fixes the robot to the "
                             "world; a quadruped's trunk must be free")
        trunk_name = floating[0]
    # Zero-pose frames of every link in the trunk frame, walking down from the trunk.
    frames: dict[str, tuple[np.ndarray, np.ndarray]] = {trunk_name: (np.zeros(3), np.eye(3))}
    stack = [trunk_name]
    while stack:
        cur = stack.pop()
        p, r = frames[cur]
        for c in children.get(cur, []):
            ln = links[c]
            frames[c] = (p + r @ ln.pos, r @ ln.rot)
            stack.append(c)

    def inert_of(name: str) -> Inertial:
        ln = links[name]
        p, r = frames[name]
        inertia, fixed = physical_inertia(ln.inertia)
        if fixed:
            notes.append(f"link {name!r}: inertia violates the triangle inequality; made physical (negative second "
                         "moments raised to a floor)")
        return Inertial(ln.mass, p + r @ ln.com, r @ inertia @ r.T)

    def geoms_of(name: str) -> list[Geom]:
        p, r = frames[name]
        return [g.transformed(p, r) for g in links[name].geoms]

    def group(name: str) -> list[str]:
        """The link and every link fixed to it (recursively)."""
        out, todo = [], [name]
        while todo:
            cur = todo.pop(0)
            out.append(cur)
            todo += [c for c in children.get(cur, []) if links[c].joint_type == "fixed"]
        return out

    def movable_children(grp: list[str]) -> list[str]:
        return [c for g in grp for c in children.get(g, []) if links[c].joint_type != "fixed"]

    trunk_group = group(trunk_name)
    trunk_inert = Inertial.combine([inert_of(n) for n in trunk_group])
    if trunk_inert.mass <= 0:
        raise _err(path, f"no trunk: the root link {trunk_name!r} (with the links fixed to it) has no mass")
    starts = movable_children(trunk_group)
    if not starts:
        raise _err(path, f"no legs: no movable joint leaves the trunk {trunk_name!r}")
    chains: list[list[str]] = []
    for s in starts:
        chain = [s]
        while True:
            nxt = movable_children(group(chain[-1]))
            if len(nxt) > 1:
                raise _err(path, f"the leg from joint {links[s].joint_name!r} branches after joint "
                                 f"{links[chain[-1]].joint_name!r} (into {', '.join(links[n].joint_name or n for n in nxt)})")
            if not nxt:
                break
            chain.append(nxt[0])
        bad = [links[c] for c in chain if c != trunk_name and links[c].joint_type != "hinge"]
        if bad:
            raise _err(path, f"the leg from joint {links[s].joint_name!r} has a {bad[0].joint_type} joint "
                             f"{bad[0].joint_name!r}; a leg's joints must be revolute")
        if len(chain) != 3:
            names = ", ".join(repr(links[c].joint_name) for c in chain)
            raise _err(path, f"the chain from the trunk at joint {links[s].joint_name!r} has {len(chain)} revolute "
                             f"joint(s) ({names}); a leg needs 3 (hip_roll, hip_pitch, knee)")
        chains.append(chain)

    def anchor(name: str) -> np.ndarray:
        p, r = frames[name]
        return p + r @ links[name].anchor

    labelled: dict[str, list[str]] = {}
    for chain in chains:
        a = anchor(chain[0])
        if abs(a[0]) < 1e-9 or abs(a[1]) < 1e-9:
            raise _err(path, f"the hip joint {links[chain[0]].joint_name!r} at {np.round(a, 4).tolist()} m lies on the "
                             "trunk's x or y axis, so front/rear or left/right is undefined")
        lab = ("F" if a[0] > 0 else "R") + ("L" if a[1] > 0 else "R")
        if lab in labelled:
            raise _err(path, f"two legs in the {lab} quadrant (joints {links[labelled[lab][0]].joint_name!r} and "
                             f"{links[chain[0]].joint_name!r})")
        labelled[lab] = chain
    found = [lab for lab in LEGS if lab in labelled]
    if len(found) != 4:
        raise _err(path, f"found {len(found)} legs ({', '.join(found)}), a quadruped needs 4")

    def resolve(role: str, spec: str | Sequence[str] | None, pick: int) -> dict[str, str] | None:
        """Leg → link name for the thigh (pick=1) or calf (pick=2) group; None if a default pattern does not fit."""
        groups = {lab: group(labelled[lab][pick]) for lab in LEGS}
        if spec is not None and not isinstance(spec, str):
            names = list(spec)
            missing = [n for n in names if n not in links]
            if missing:
                raise _err(path, f"{role} link(s) {', '.join(map(repr, missing))} do not exist in the file")
            out: dict[str, str] = {}
            for n in names:
                owner = [lab for lab, grp in groups.items() if n in grp]
                if not owner:
                    between = "hip_pitch and knee joints" if pick == 1 else "knee joint and the foot"
                    raise _err(path, f"link {n!r} given as a {role} is not between a leg's {between}")
                if owner[0] in out:
                    raise _err(path, f"two {role} links given for leg {owner[0]}: {out[owner[0]]!r}, {n!r}")
                out[owner[0]] = n
            lacking = [lab for lab in LEGS if lab not in out]
            if lacking:
                raise _err(path, f"no {role} link given for leg(s) {', '.join(lacking)}")
            return out
        patterns = [spec] if isinstance(spec, str) else None
        if patterns is None:
            return None
        out = {}
        for lab, grp in groups.items():
            hits = [n for n in grp if _match(n, patterns[0])]
            if len(hits) != 1:
                raise _err(path, f"{role} pattern {patterns[0]!r} matches {len(hits)} link(s) of leg {lab} "
                                 f"({', '.join(hits) or 'none'}; links there: {', '.join(grp)}); it must match one")
            out[lab] = hits[0]
        return out

    thighs = resolve("thigh", thigh, 1)
    calves = resolve("calf", calf, 2)
    if thighs is None or calves is None:
        chosen: tuple[dict[str, str] | None, dict[str, str] | None] | None = None
        for tp, cp in DEFAULT_NAMING:
            try:
                chosen = (thighs if thighs is not None else resolve("thigh", tp, 1),
                          calves if calves is not None else resolve("calf", cp, 2))
            except RobotFileError:
                continue
            break
        if chosen is None:
            chosen = (thighs or {lab: labelled[lab][1] for lab in LEGS}, calves or {lab: labelled[lab][2] for lab in LEGS})
            notes.append("thigh/calf: no default naming fits every leg; took the 2nd and 3rd links of each chain")
        thighs, calves = chosen
    assert thighs is not None and calves is not None

    legs = []
    for lab in LEGS:
        chain = labelled[lab]
        order = list(JOINT_TYPES)
        if joint_types is not None:
            for jt, pat in joint_types.items():
                if jt not in JOINT_TYPES:
                    raise ValueError(f"joint_types: unknown joint type {jt!r}; use {list(JOINT_TYPES)}")
                jn = [links[c].joint_name or "" for c in chain]
                hits = [k for k, n in enumerate(jn) if (_match(n, pat) if isinstance(pat, str) else n in pat)]
                if len(hits) != 1:
                    raise _err(path, f"joint_types[{jt!r}] = {pat!r} matches {len(hits)} joint(s) of leg {lab} "
                                     f"({', '.join(jn)}); it must match one")
                if hits[0] != JOINT_TYPES.index(jt):
                    raise _err(path, f"leg {lab}: joint {jn[hits[0]]!r} is the {jt} by joint_types but sits at "
                                     f"chain position {hits[0] + 1}; glamdring needs hip_roll → hip_pitch → knee")
        joints = []
        for k, c in enumerate(chain):
            ln = links[c]
            jt = order[k]
            ax = frames[c][1] @ ln.axis
            ax = ax / np.linalg.norm(ax)
            dot = float(ax @ EXPECTED_AXES[jt])
            if abs(dot) < math.cos(math.radians(AXIS_TOLERANCE_DEG)):
                want = "±x" if jt == "hip_roll" else "±y"
                raise _err(path, f"leg {lab}: the {jt} joint {ln.joint_name!r} has axis {np.round(ax, 3).tolist()} in "
                                 f"the trunk frame, not along {want}")
            sign = 1 if dot > 0 else -1
            if ln.limits is not None:
                lo, hi = sorted((sign * ln.limits[0], sign * ln.limits[1]))
                limits, from_file = (float(lo), float(hi)), True
            else:
                limits, from_file = DEFAULT_JOINT_LIMITS[jt], False
            joints.append(JointInfo(ln.joint_name or c, jt, anchor(c), sign * ax, sign, limits, from_file,
                                    ln.effort, ln.velocity))
        kn = joints[2]
        hip_grp, thigh_grp, calf_grp = (group(c) for c in chain)
        # Foot: a link fixed to the calf, else the calf's farthest sphere, else its farthest collision point.
        fixed_kids = [n for n in calf_grp if n != chain[2]]
        named = [n for n in fixed_kids if any(_match(n, p) for p in FOOT_PATTERNS)]
        foot_link: str | None = None
        foot_inert: Inertial | None = None
        calf_parts = list(calf_grp)
        calf_geoms = [g for n in calf_grp for g in geoms_of(n)]
        if named or fixed_kids:
            cands = named or fixed_kids
            foot_link = max(cands, key=lambda n: float(np.linalg.norm(frames[n][0] - kn.anchor)))
            foot_parts = group(foot_link)
            spheres = [g for n in foot_parts for g in geoms_of(n) if g.kind == "sphere"]
            if spheres:
                sph = max(spheres, key=lambda g: g.size[0])
                foot, radius = sph.pos.copy(), float(sph.size[0])
            else:
                foot, radius = frames[foot_link][0].copy(), DEFAULT_FOOT_RADIUS
            foot_inert = Inertial.combine([inert_of(n) for n in foot_parts])
            calf_parts = [n for n in calf_grp if n not in foot_parts]
        else:
            spheres = [g for g in calf_geoms if g.kind == "sphere"]
            if spheres:
                sph = max(spheres, key=lambda g: float(np.linalg.norm(g.pos - kn.anchor)))
                foot, radius = sph.pos.copy(), float(sph.size[0])
            elif calf_geoms:
                pts = np.vstack([g.points() for g in calf_geoms])
                far = pts[int(np.argmax(np.linalg.norm(pts - kn.anchor, axis=1)))]
                d = far - kn.anchor
                radius = DEFAULT_FOOT_RADIUS
                foot = far - radius * d / np.linalg.norm(d)
            else:
                raise _err(path, f"leg {lab}: no foot: the calf {calves[lab]!r} has no link fixed to it and no "
                                 "collision geometry to find its end")
        if np.linalg.norm(foot - kn.anchor) < 1e-6 or np.linalg.norm(kn.anchor - joints[1].anchor) < 1e-6:
            raise _err(path, f"leg {lab}: zero-length thigh or calf (knee joint at the hip-pitch joint or the foot)")
        thigh_in = Inertial.combine([inert_of(n) for n in thigh_grp])
        calf_in = Inertial.combine([inert_of(n) for n in calf_parts])
        hip_in = Inertial.combine([inert_of(n) for n in hip_grp])
        shank_mass = calf_in.mass + (foot_inert.mass if foot_inert is not None else 0.0)
        for part, link_name, m in (("hip", chain[0], hip_in.mass), ("thigh", thighs[lab], thigh_in.mass),
                                   ("calf", calves[lab], shank_mass)):
            if m <= 0:
                raise _err(path, f"leg {lab}: the {part} {link_name!r} has no mass (no <inertial>); every moving "
                                 "link needs one")
        legs.append(Leg(lab, (joints[0], joints[1], joints[2]), chain[0], thighs[lab], calves[lab], foot_link,
                        hip_in, thigh_in, calf_in, foot_inert, foot, radius,
                        tuple(g for n in hip_grp for g in geoms_of(n)),
                        (capsule(joints[1].anchor, kn.anchor, LINK_RADIUS),),
                        (capsule(kn.anchor, foot, min(0.8 * LINK_RADIUS, radius)),)))
    name = links[trunk_name].name
    robot_name = path.stem if kind == "mjcf" else _urdf_robot_name(path) or path.stem
    return Assembled(name=robot_name, trunk_link=name, trunk=trunk_inert,
                     trunk_geoms=tuple(g for n in trunk_group for g in geoms_of(n)),
                     legs=(legs[0], legs[1], legs[2], legs[3]))


def _urdf_robot_name(path: Path) -> str | None:
    return ET.parse(path).getroot().get("name")
