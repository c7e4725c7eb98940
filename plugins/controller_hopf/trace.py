"""Open-loop traces of the CPG alone (no robot): for plots, the ``cpg trace`` command and cross-engine checks."""

from __future__ import annotations

import attrs
import numpy as np

from glamdring_core.base.errors import FieldError
from glamdring_core.env.gaits import (
    phase_row_from_matrix,
    time_averaged_phase_matrix,
)
from glamdring_core.robot.design import stance_angles

#: Joint limits [hip_roll, hip_pitch, knee] (rad) used by :func:`open_loop_targets` when the caller gives none:
#: the Unitree Go2 ranges (MuJoCo Menagerie ``go2.xml``: abduction ±1.0472, hip −1.5708…3.4907,
#: knee −2.7227…−0.83776). Only a default for stand-alone traces; robots pass their own limits.
DEFAULT_JOINT_LOW = (-1.0472, -1.5708, -2.7227)
DEFAULT_JOINT_HIGH = (1.0472, 3.4907, -0.83776)
#: Default leg for stand-alone traces: a mid-box leg l_u = l_l = 0.3 m standing at 0.75 (l_u + l_l).
DEFAULT_LEG = (0.3, 0.3)
STANCE_HEIGHT_FRACTION = 0.75


@attrs.frozen
class CPGTrace:
    """An open-loop CPG trace, sampled every control step from t = 0.

    :ivar t: times (T,) in s. :ivar x: in-phase states (T, 4). :ivar y: quadrature states (T, 4).
    :ivar targets: joint targets (T, 12) in rad, leg-major FL, FR, RL, RR × [hr, hp, k].
    :ivar omega: ω in rad/s. :ivar mu: μ. :ivar gait: the canonical gait of φ. :ivar phi: phase matrix (4, 4) rad.
    :ivar s: scales (3,) rad/unit. :ivar b: offsets (3,) rad. :ivar dt: control period in s.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    targets: np.ndarray
    omega: float
    mu: float
    gait: str
    phi: np.ndarray
    s: np.ndarray
    b: np.ndarray
    dt: float

    def steady(self, fraction: float = 0.5) -> slice:
        """Slice of the last ``fraction`` of the samples (the settled part)."""
        return slice(int(len(self.t) * (1.0 - fraction)), None)

    def measured_frequency(self, fraction: float = 0.5) -> float:
        """Angular frequency (rad/s) fitted to the unwrapped phases of all legs over the settled part."""
        return measured_frequency(self.t[self.steady(fraction)], self.x[self.steady(fraction)],
                                  self.y[self.steady(fraction)])

    def measured_radius(self, fraction: float = 0.5) -> float:
        """Mean oscillator radius over the settled part."""
        sl = self.steady(fraction)
        return float(np.mean(np.hypot(self.x[sl], self.y[sl])))

    def measured_phases(self, fraction: float = 0.5) -> np.ndarray:
        """Leading row φ_0j (4,) in rad of the time-averaged phase matrix over the settled part."""
        sl = self.steady(fraction)
        return phase_row_from_matrix(time_averaged_phase_matrix(self.x[sl], self.y[sl]))


def measured_frequency(t, x, y) -> float:
    """Least-squares slope (rad/s) of the unwrapped phase atan2(y, x), averaged over oscillators; t (T,), x/y (T, k)."""
    theta = np.unwrap(np.arctan2(np.asarray(y), np.asarray(x)), axis=0)
    t = np.asarray(t, dtype=float)
    tc = t - t.mean()
    slopes = (tc[:, None] * (theta - theta.mean(axis=0))).sum(axis=0) / (tc * tc).sum()
    return float(np.mean(slopes))


def default_stance(l_upper: float = DEFAULT_LEG[0], l_lower: float = DEFAULT_LEG[1]) -> np.ndarray:
    """Stance [hr, hp, k] (rad) of a leg standing at 0.75 (l_u + l_l) below the hip (hip roll 0)."""
    pose = stance_angles(l_upper, l_lower, STANCE_HEIGHT_FRACTION * (l_upper + l_lower))
    if pose is None:
        raise FieldError("<cli>", "leg", [l_upper, l_lower], "link lengths that can stand at 0.75 (l_u + l_l)",
                         "no stance pose")
    return np.array([0.0, pose[0], pose[1]])


