"""Content checks of a bundle's robot files and ONNX actor, run before MuJoCo, PyBullet or onnxruntime see them.

The manifest (:mod:`glamdring_core.bundle.manifest`) says whether a file is the one the run wrote; these checks say whether
a file is one glamdring *could* have written, so a bundle that was edited and re-signed on purpose, or one written
before manifests, still cannot crash or redirect the reader:

* ``robot.xml`` (MJCF): at most :data:`MAX_ROBOT_BYTES`, well-formed XML whose root is ``<mujoco>``, no
  ``<include>`` and no attribute naming a file or folder (``file``, ``filename``, ``meshdir``, ``texturedir``,
  ``assetdir``: glamdring's models use only built-in shapes and textures, so nothing outside the bundle is ever
  opened), the joint names and order the bundle recorded (``manifest.json`` ``layout.joints``, else the 12 joints
  glamdring writes), and it must compile in MuJoCo with one free joint and 12 actuators.
* ``robot.urdf``: the same size, XML, no-file-reference rules; its revolute joints are the 12 joints.
* ``policy.onnx``: a parseable ONNX model with weights inside the file (no external data), standard operators
  only, one input ``obs`` of shape (batch, obs_dim) and one output ``action`` of shape (batch, action_dim), the
  sizes ``policy.json`` records.

Each failure is a :class:`~glamdring_core.base.errors.BundleError` naming the file and what is wrong.
"""

from __future__ import annotations

import stat
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import mujoco

from glamdring_core.base.atomic_io import regular_stat
from glamdring_core.base.errors import BundleError
from glamdring_core.robot.family import default_layout

#: Largest robot file read (bytes): glamdring's MJCF/URDF are ≈ 10 kB.
MAX_ROBOT_BYTES = 4 * 1024 * 1024
#: Attributes that would make MuJoCo or PyBullet open another file.
FILE_ATTRIBUTES = ("file", "filename", "meshdir", "texturedir", "assetdir")
#: Operator domains an exported actor uses (the default ONNX domain).
ONNX_DOMAINS = ("", "ai.onnx")


def expected_joints() -> list[str]:
    """The joint names a bundle that records no layout carries, in order: the default robot family's joint names (every leg × every joint
    type, leg-major)."""
    return list(default_layout().joint_names)


def _read_xml(path: Path) -> Any:


    path = Path(path)
    st = regular_stat(path)
    if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_ROBOT_BYTES:
        raise BundleError(f"{path}: not a regular file of at most {MAX_ROBOT_BYTES} bytes")
    data = path.read_bytes()
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise BundleError(f"{path}: holds a DOCTYPE/ENTITY declaration, which glamdring never writes")
    try:
        root = ET.fromstring(data)
    except (ET.ParseError, ValueError) as exc:
        raise BundleError(f"{path}: not well-formed XML ({str(exc)[:120]})") from None
    for el in root.iter():
        if el.tag == "include":
            raise BundleError(f"{path}: <include> element (file {el.get('file')!r}); a bundle's robot file must "
                              "be self-contained")
        for attr in FILE_ATTRIBUTES:
            if attr in el.attrib:
                raise BundleError(f"{path}: <{el.tag} {attr}={el.attrib[attr][:80]!r}> refers to another file; a "
                                  "bundle's robot file uses no outside files")
    return root, data


def mjcf_joints(path: Path) -> list[str]:
    """The hinge joints of an MJCF file, in document order (names; after :func:`_read_xml`'s checks)."""
    root, _ = _read_xml(path)
    return _hinges(root)


def _hinges(root: Any) -> list[str]:
    """Named joints of an MJCF tree other than the free trunk joint (``<freejoint>``, or ``<joint type="free">``
    as MuJoCo's own writer spells it)."""
    return [el.get("name", "") for el in root.iter("joint") if el.get("name") is not None and el.get("type") != "free"]


def check_mjcf(path: str | Path, joints: list[str] | None = None) -> None:
    """Refuse a ``robot.xml`` that glamdring could not have written (see the module docstring); ``joints`` is the
    recorded layout (default :func:`expected_joints`)."""
    path = Path(path)
    root, data = _read_xml(path)
    if root.tag != "mujoco":
        raise BundleError(f"{path}: root element <{root.tag}>, expected <mujoco>")
    want = list(joints) if joints is not None else expected_joints()
    have = _hinges(root)
    if have != want:
        raise BundleError(f"{path}: joints {have[:4]}… ({len(have)}) differ from the bundle's layout {want[:4]}… "
                          f"({len(want)}); another robot's model?")

    try:
        model = mujoco.MjModel.from_xml_string(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise BundleError(f"{path}: MuJoCo cannot load it ({' '.join(str(exc).split())[:160]})") from None
    if model.nu != len(want) or model.nq != 7 + len(want):
        raise BundleError(f"{path}: {model.nu} actuators and {model.nq} position coordinates; expected {len(want)} "
                          f"and {7 + len(want)} (a free trunk and {len(want)} hinges)")


def check_urdf(path: str | Path, joints: list[str] | None = None) -> None:
    """Refuse a ``robot.urdf`` with outside file references or another joint layout."""
    path = Path(path)
    root, _ = _read_xml(path)
    if root.tag != "robot":
        raise BundleError(f"{path}: root element <{root.tag}>, expected <robot>")
    want = list(joints) if joints is not None else expected_joints()
    have = [el.get("name", "") for el in root.iter("joint") if el.get("type") == "revolute"]
    if have != want:
        raise BundleError(f"{path}: revolute joints {have[:4]}… ({len(have)}) differ from the bundle's layout "
                          f"{want[:4]}… ({len(want)})")


def _dims(value_info: Any) -> list[Any]:
    dims = value_info.type.tensor_type.shape.dim
    return [d.dim_value if d.HasField("dim_value") else (d.dim_param or None) for d in dims]


def check_onnx(path: str | Path, obs_dim: int, action_dim: int) -> None:
    """Refuse a ``policy.onnx`` that is not an actor of ``obs_dim`` inputs and ``action_dim`` outputs (see the
    module docstring)."""
    import onnx  # deferred: onnx (checking the actor)

    path = Path(path)
    if path.is_symlink() or not path.is_file():
        raise BundleError(f"{path}: missing or not a regular file")
    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception as exc:  # protobuf's DecodeError and friends: a file that is not an ONNX model
        raise BundleError(f"{path}: not a valid ONNX model ({type(exc).__name__}: {str(exc)[:100]})") from None
    g = model.graph
    for t in g.initializer:
        if t.data_location == onnx.TensorProto.EXTERNAL:
            raise BundleError(f"{path}: weights stored outside the file ({t.name}); glamdring's actors hold theirs")
    for node in g.node:
        if node.domain not in ONNX_DOMAINS:
            raise BundleError(f"{path}: operator {node.op_type!r} of domain {node.domain!r}; only standard ONNX "
                              "operators are allowed")
    init_names = {t.name for t in g.initializer}
    inputs = [i for i in g.input if i.name not in init_names]
    if len(inputs) != 1 or inputs[0].name != "obs" or len(g.output) != 1 or g.output[0].name != "action":
        raise BundleError(f"{path}: inputs {[i.name for i in inputs]} and outputs {[o.name for o in g.output]}; "
                          "expected one input 'obs' and one output 'action'")
    i_dims, o_dims = _dims(inputs[0]), _dims(g.output[0])
    if len(i_dims) != 2 or i_dims[1] != obs_dim or len(o_dims) != 2 or o_dims[1] != action_dim:
        raise BundleError(f"{path}: input shape {i_dims} and output shape {o_dims}; the bundle's policy.json "
                          f"records (batch, {obs_dim}) → (batch, {action_dim})")
    for vi, name in ((inputs[0], "obs"), (g.output[0], "action")):
        if vi.type.tensor_type.elem_type != onnx.TensorProto.FLOAT:
            raise BundleError(f"{path}: {name} is not float32")


def onnx_session(path: str | Path) -> Any:
    """An onnxruntime CPU session of ``path`` (:class:`BundleError` when onnxruntime cannot load it)."""
    import onnxruntime as ort  # deferred: onnxruntime (running the actor)

    try:
        return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime's own exception types (InvalidProtobuf, Fail, …)
        raise BundleError(f"{path}: onnxruntime cannot load it ({' '.join(str(exc).split())[:160]})") from None
