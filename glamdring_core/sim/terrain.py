"""Ground the robots walk on (``[task] terrain``): flat, rough or a slope, one heightfield both engines load.

``flat`` is today's infinite plane. ``rough`` is a Gaussian random surface: white noise on a
:attr:`Terrain.resolution` grid, low-pass filtered to features about :attr:`Terrain.wavelength` long and scaled to
the RMS height :attr:`Terrain.rms` about z = 0. ``slope`` is a uniform uphill grade along +x of
:attr:`Terrain.slope` degrees. Every episode starts on flat ground: the surface is blended in between
:data:`FLAT_UNTIL` and :data:`FLAT_UNTIL` + :data:`BLEND` m ahead of the spawn point, so a robot is put down standing
as on the plane. The heightfield spans :data:`X_RANGE` × :data:`Y_HALF` (longer than 20 s at 2 m/s); beyond it the
plane, lowered below the lowest point of the surface, catches a robot.

The same :meth:`Terrain.heights` array goes into MuJoCo (an ``hfield`` geom, :func:`add_to_mjspec`, also written to
the bundle's ``robot.xml``) and PyBullet (a ``GEOM_HEIGHTFIELD`` body per env); ``tests/test_terrain.py`` checks
that both engines put the ground at the same height.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import attrs
import mujoco
import numpy as np
from scipy.ndimage import gaussian_filter

KINDS = ("flat", "rough", "slope")
X_RANGE = (-2.0, 48.0)
"""x extent of the heightfield (m): a 20 s training episode at the largest v_max of a quick spec (2 m/s) stays on it."""
Y_HALF = 3.0
"""Half width of the heightfield (m) about the spawn line y = 0."""
FLAT_UNTIL = 0.5
"""The surface is flat (z = 0) up to this x (m): the spawn area."""
BLEND = 1.0
"""Length (m) over which the surface blends in from flat after :data:`FLAT_UNTIL`."""
SPAWN_Y = 1.5
"""Half range (m) of a training episode's random lateral spawn offset on uneven ground (resets with noise): each
episode walks another strip of the surface, so a policy cannot learn one track by heart. Evaluations spawn at y = 0."""
PLANE_CLEARANCE = 0.01
"""How far (m) the fallback plane lies below the lowest point of the surface."""


@attrs.frozen
class Terrain:
    """A ground surface (SI units). ``flat`` needs no heightfield (:attr:`is_flat`)."""

    kind: str = attrs.field(default="flat", validator=attrs.validators.in_(KINDS))
    rms: float = 0.02
    """RMS height (m) of ``rough`` about z = 0. 2 cm: the scale of a lawn, gravel or a trail, a tenth of a Go2-sized
    robot's 0.2 m foot clearance below the hip in a trot — enough that leg length matters, not a stair."""
    wavelength: float = 0.5
    """Feature length (m) of ``rough``: the Gaussian filter's σ is wavelength / 4, so bumps are about this long,
    one to two steps of a 0.3 m-legged robot."""
    slope: float = 5.0
    """Uphill grade (degrees) of ``slope`` along +x; 5° is a wheelchair ramp's limit."""
    seed: int = 0
    """Seed of the ``rough`` surface: the same ground for every search seed, so seeds compare designs, not grounds."""
    resolution: float = 0.05
    """Grid spacing (m) of the heightfield, about a foot diameter."""

    @property
    def is_flat(self) -> bool:
        return self.kind == "flat"

    @property
    def shape(self) -> tuple[int, int]:
        """(rows along y, columns along x) of :meth:`heights`."""
        nx = int(round((X_RANGE[1] - X_RANGE[0]) / self.resolution)) + 1
        ny = int(round(2 * Y_HALF / self.resolution)) + 1
        return ny, nx

    @property
    def x(self) -> np.ndarray:
        return np.linspace(X_RANGE[0], X_RANGE[1], self.shape[1])

    @property
    def y(self) -> np.ndarray:
        return np.linspace(-Y_HALF, Y_HALF, self.shape[0])

    def heights(self) -> np.ndarray:
        """Surface height z (m) on the grid: rows along y (from −:data:`Y_HALF`), columns along x (from
        ``X_RANGE[0]``). Read-only; computed once per terrain."""
        return _surface(self)

    def height_at(self, x: float, y: float) -> float:
        """Bilinear surface height (m) at (x, y) on the grid (the plane's height off it)."""
        if self.is_flat:
            return 0.0
        h = self.heights()
        fx = (x - X_RANGE[0]) / self.resolution
        fy = (y + Y_HALF) / self.resolution
        if not (0 <= fx <= h.shape[1] - 1 and 0 <= fy <= h.shape[0] - 1):
            return self.plane_height
        i, j = min(int(fy), h.shape[0] - 2), min(int(fx), h.shape[1] - 2)
        ty, tx = fy - i, fx - j
        return float((1 - ty) * ((1 - tx) * h[i, j] + tx * h[i, j + 1]) + ty * ((1 - tx) * h[i + 1, j]
                                                                              + tx * h[i + 1, j + 1]))

    @property
    def plane_height(self) -> float:
        """Height (m) of the fallback plane: 0 on flat ground, else below the surface's lowest point."""
        return 0.0 if self.is_flat else float(self.heights().min()) - PLANE_CLEARANCE

    def summary(self) -> str:
        """One line for the terminal: the kind and its parameters."""
        if self.kind == "rough":
            return f"rough (RMS {self.rms * 100:.1f} cm, features ≈ {self.wavelength:.2f} m, seed {self.seed})"
        if self.kind == "slope":
            return f"slope ({self.slope:.1f}° uphill)"
        return "flat"


@lru_cache(maxsize=8)
def _surface(t: Terrain) -> np.ndarray:

    ny, nx = t.shape
    x = t.x
    blend = np.clip((x - FLAT_UNTIL) / BLEND, 0.0, 1.0)
    blend = blend * blend * (3.0 - 2.0 * blend)  # smoothstep: no kink where the surface starts
    if t.kind == "slope":
        z = np.broadcast_to(np.tan(np.radians(t.slope)) * np.maximum(x - FLAT_UNTIL, 0.0) * blend, (ny, nx)).copy()
    elif t.kind == "rough":
        noise = np.random.default_rng([int(t.seed), 0x7E77]).standard_normal((ny, nx))
        field = gaussian_filter(noise, sigma=t.wavelength / 4.0 / t.resolution, mode="wrap")
        z = field * (t.rms / max(float(field.std()), 1e-12)) * blend[None, :]
    else:
        z = np.zeros((ny, nx))
    z.setflags(write=False)
    return z


def add_to_mjspec(spec: Any, terrain: Terrain | None, friction: str | None = None) -> None:
    """Add ``terrain``'s heightfield to a ``mujoco.MjSpec`` (no change for flat ground): an ``hfield`` asset named
    ``terrain`` and a world geom of it that collides as the floor does, with the floor's ``friction`` (three
    numbers) when given; every plane of the world body is lowered to :attr:`Terrain.plane_height`."""

    if terrain is None or terrain.is_flat:
        return
    h = terrain.heights()
    lo, hi = float(h.min()), float(h.max())
    span = max(hi - lo, 1e-6)
    ny, nx = h.shape
    hf = spec.add_hfield(name="terrain", nrow=ny, ncol=nx,
                         size=[(X_RANGE[1] - X_RANGE[0]) / 2, Y_HALF, span, 0.1])
    hf.userdata = ((h - lo) / span).ravel().tolist()
    floor = None
    for g in spec.worldbody.geoms:
        if g.type == mujoco.mjtGeom.mjGEOM_PLANE:
            g.pos = [g.pos[0], g.pos[1], terrain.plane_height]
            floor = g
    geom = spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                                   pos=[(X_RANGE[0] + X_RANGE[1]) / 2, 0.0, lo])
    if floor is not None:
        geom.contype, geom.conaffinity, geom.condim = floor.contype, floor.conaffinity, floor.condim
        geom.friction, geom.solref, geom.material = floor.friction, floor.solref, floor.material
    if friction is not None:
        geom.friction = [float(v) for v in friction.split()]


def mjcf_with_terrain(xml: str, terrain: Terrain | None) -> str:
    """An MJCF document with ``terrain`` added (:func:`add_to_mjspec`); the text unchanged on flat ground."""
    if terrain is None or terrain.is_flat:
        return xml

    spec = mujoco.MjSpec.from_string(xml)
    add_to_mjspec(spec, terrain)
    return spec.to_xml()


def compile_with_terrain(xml: str, terrain: Terrain | None) -> Any:
    """``mujoco.MjModel`` of an MJCF document on ``terrain``."""

    if terrain is None or terrain.is_flat:
        return mujoco.MjModel.from_xml_string(xml)
    spec = mujoco.MjSpec.from_string(xml)
    add_to_mjspec(spec, terrain)
    return spec.compile()
