"""``glamdring render``: a video of the selected design walking under its policy, on a machine without a display.

1. The gait is replayed in plain MuJoCo by :class:`glamdring_core.bundle.deploy.Controller` from the bundle (the same
   control loop as evaluation), recording the robot's pose at the video frame rate.
2. The poses are drawn from a camera that follows the trunk:

   * ``mujoco`` — MuJoCo's offscreen renderer with a headless OpenGL (``MUJOCO_GL=egl``, then ``osmesa``), in a
     child process because MuJoCo picks its OpenGL platform when it is imported; the ``track`` camera of the
     bundle's ``robot.xml``;
   * ``pybullet`` — the fallback that needs only pip packages: PyBullet's built-in software renderer
     (``ER_TINY_RENDERER``) drawing the bundle's ``robot.urdf`` in the same poses.

3. Frames are encoded with imageio: MP4 (H.264 through the ``imageio-ffmpeg`` wheel's ffmpeg) or GIF (Pillow).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from glamdring_core.base.atomic_io import atomic_path, refuse_nul, refuse_special
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.limits import check_api
from glamdring_core.bundle.artefacts import check_urdf
from glamdring_core.bundle.deploy import Controller
from glamdring_core.bundle.load import ROBOT_ARTEFACTS, joint_layout, verify
from glamdring_core.extend.registry import registry

#: Default video size (px) and frame rate (frames/s).
WIDTH, HEIGHT, FPS = 640, 360, 30
#: GIFs are drawn smaller and slower (file size).
GIF_WIDTH, GIF_HEIGHT, GIF_FPS = 400, 225, 20
#: Headless OpenGL platforms tried for MuJoCo, in order.
MUJOCO_GL_PLATFORMS = ("egl", "osmesa")


def trajectory(directory: str | Path, seconds: float, fps: int) -> tuple[np.ndarray, float, dict[str, Any]]:
    """(poses (F, 19) — free-joint qpos then the 12 joints —, frame period in s, rollout metrics) of the bundle's
    design walking for ``seconds`` (it keeps simulating after a fall, so the video shows it)."""

    d = Path(directory)
    ctrl = Controller.from_bundle(d)
    every = max(1, int(round(1.0 / (fps * ctrl.control_dt))))
    res = ctrl.rollout(d / "robot.xml", seconds=seconds, settle_seconds=0.0, record_every=every, stop_on_fall=False)
    return np.asarray(res.pop("qpos")), float(res.pop("frame_dt")), res


def _write_video(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """MP4 (H.264, yuv420p, through imageio's ffmpeg plugin and the imageio-ffmpeg binary) or GIF (Pillow)."""

    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            from PIL import Image  # deferred: Pillow/imageio (writing a video)

            images = [Image.fromarray(f) for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=int(round(1000.0 / fps)), loop=0, optimize=True)
        else:
            import imageio.v2 as imageio  # deferred: Pillow/imageio (writing a video)

            writer: Any = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7,
                                             pixelformat="yuv420p", macro_block_size=8)
            with writer:
                for f in frames:
                    writer.append_data(f)
    return path


def render_mujoco(xml: Path, poses: np.ndarray, path: Path, fps: float, width: int, height: int) -> Path:
    """Draw ``poses`` with MuJoCo's offscreen renderer (in this process: MUJOCO_GL must already be headless)."""

    model = mujoco.MjModel.from_xml_path(str(xml))
    model.vis.global_.offwidth, model.vis.global_.offheight = max(width, 640), max(height, 480)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
    frames = []
    for qpos in poses:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=cam if cam >= 0 else -1)
        frames.append(renderer.render().copy())
    renderer.close()
    return _write_video(frames, path, fps)


def painter(name: str, urdf: Path, width: int = WIDTH, height: int = HEIGHT) -> Any:
    """The registered painter ``name`` (``glamdring_register_painters``, :class:`glamdring_core.extend.contracts.Painter`)
    loaded with the robot of ``urdf``, drawing ``width`` × ``height`` frames."""

    return registry("painter").get(name)(urdf, width, height)


def PyBulletPainter(urdf: Path, width: int = WIDTH, height: int = HEIGHT) -> Any:
    """The ``pybullet`` painter (:func:`painter`): PyBullet's software renderer, no OpenGL needed."""
    return painter("pybullet", urdf, width, height)


def render_pybullet(urdf: Path, poses: np.ndarray, path: Path, fps: float, width: int, height: int) -> Path:
    """Draw ``poses`` with PyBullet's software renderer (no OpenGL needed) and encode them."""
    drawer = PyBulletPainter(urdf, width, height)
    try:
        frames = [drawer.draw(q) for q in poses]
    finally:
        drawer.close()
    return _write_video(frames, path, fps)


def _mujoco_in_child(xml: Path, poses_file: Path, path: Path, fps: float, width: int, height: int,
                     platform: str) -> tuple[bool, str]:
    env = {**os.environ, "MUJOCO_GL": platform, "PYOPENGL_PLATFORM": platform}
    args = [sys.executable, "-m", "glamdring_core.report.video", "--worker", str(xml), str(poses_file), str(path),
            json.dumps({"fps": fps, "width": width, "height": height})]
    try:
        res = subprocess.run(args, env=env, capture_output=True, text=True, timeout=900)
    except (OSError, subprocess.SubprocessError) as exc:
        return False, str(exc)
    return res.returncode == 0 and path.exists(), (res.stderr.strip().splitlines() or [""])[-1]


def render_bundle(directory: str | Path, out: str | Path, seconds: float = 10.0, engine: str = "auto",
                  width: int | None = None, height: int | None = None) -> dict[str, Any]:
    """Write a video (``.mp4`` or ``.gif``) of the bundle's design walking; returns what was written and how.

    :param engine: ``auto`` (MuJoCo offscreen where a headless OpenGL works, else PyBullet's software renderer),
        ``mujoco`` or ``pybullet``.
    """

    refuse_nul(out, "--out")
    d, path = Path(directory), Path(out)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise GlamdringError(f"--out {path}: the video must be a .mp4 or .gif file")
    refuse_special(path)
    seconds = check_api("render", "seconds", seconds)
    if engine not in ("auto", "mujoco", "pybullet"):
        raise GlamdringError(f"--engine {engine}: allowed auto, mujoco or pybullet")
    manifest = verify(d, ROBOT_ARTEFACTS)  # robot.xml is checked again by the rollout (artefacts.check_mjcf)
    if engine in ("auto", "pybullet"):
        check_urdf(d / "robot.urdf", joint_layout(manifest))
    gif = path.suffix.lower() == ".gif"
    fps = GIF_FPS if gif else FPS
    width = width or (GIF_WIDTH if gif else WIDTH)
    height = height or (GIF_HEIGHT if gif else HEIGHT)
    poses, frame_dt, metrics = trajectory(d, seconds, fps)
    fps_real = 1.0 / frame_dt
    tried: list[str] = []
    used = None
    if engine in ("auto", "mujoco"):
        with tempfile.TemporaryDirectory(dir=path.parent if path.parent.exists() else None) as tmp:
            poses_file = Path(tmp) / "poses.npy"
            np.save(poses_file, poses)
            for platform in MUJOCO_GL_PLATFORMS:
                ok, why = _mujoco_in_child(d / "robot.xml", poses_file, path, fps_real, width, height, platform)
                if ok:
                    used = f"mujoco ({platform})"
                    break
                tried.append(f"mujoco/{platform}: {why[:160]}")
    if used is None and engine in ("auto", "pybullet"):
        render_pybullet(d / "robot.urdf", poses, path, fps_real, width, height)
        used = "pybullet (tiny renderer)"
    if used is None:
        raise GlamdringError("no renderer worked: " + "; ".join(tried))
    return {"video": str(path), "renderer": used, "frames": int(len(poses)), "fps": fps_real,
            "seconds": float(len(poses) * frame_dt), "size": [width, height], "tried": tried,
            "upright": metrics["upright"], "first_fall_time": metrics["first_fall_time"]}


def _worker(argv: list[str]) -> int:
    xml, poses_file, out, opts = argv
    o = json.loads(opts)
    render_mujoco(Path(xml), np.load(poses_file), Path(out), o["fps"], o["width"], o["height"])
    return 0


if __name__ == "__main__":  # the MuJoCo rendering child (see _mujoco_in_child)
    if len(sys.argv) == 6 and sys.argv[1] == "--worker":
        raise SystemExit(_worker(sys.argv[2:]))
    raise SystemExit("usage: python -m glamdring_core.report.video --worker XML POSES.npy OUT OPTIONS_JSON")
