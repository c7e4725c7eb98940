"""Planar leg kinematics shared by bounds, stance pose, robot description and controllers.

Conventions (SI, body frame x forward, y left, z up; Go2-style joint signs):

* A leg is hip-roll (axis +x) → hip-pitch (axis +y) → upper link of length ``l_upper`` along −z → knee (axis +y)
  → lower link of length ``l_lower`` along −z → foot. All joint angles 0 = leg straight down.
* Positive hip-pitch swings the knee backward (rotation about +y); knee angles are ≤ 0 (the shank folds
  forward under the thigh, the knee points backward, as on Unitree Go2).
* Legs are ordered FL, FR, RL, RR and joints leg-major: ``[FL_hr, FL_hp, FL_k, FR_hr, ...]``; the layout (leg and
  joint names, counts, array order) is :data:`glamdring_core.base.layout.QUADRUPED`.
"""

from __future__ import annotations

import math

import numpy as np

from glamdring_core.base.layout import QUADRUPED

#: The built-in quadruped's leg names (FL, FR, RL, RR): :attr:`glamdring_core.base.layout.QUADRUPED.legs`.
LEGS: tuple[str, ...] = QUADRUPED.legs
#: Its joint types, proximal to distal: :attr:`glamdring_core.base.layout.QUADRUPED.joint_types`.
JOINT_TYPES: tuple[str, ...] = QUADRUPED.joint_types


def foot_position_sagittal(l_upper: float, l_lower: float, hip_pitch, knee):
    """Foot position (x, z) in m relative to the hip-pitch axis for the given angles (rad); vectorised."""
    hip_pitch = np.asarray(hip_pitch, dtype=float)
    knee = np.asarray(knee, dtype=float)
    x = -l_upper * np.sin(hip_pitch) - l_lower * np.sin(hip_pitch + knee)
    z = -l_upper * np.cos(hip_pitch) - l_lower * np.cos(hip_pitch + knee)
    return x, z


def hip_to_foot_distance(l_upper: float, l_lower: float, knee: float) -> float:
    """Distance (m) from the hip-pitch axis to the foot at knee angle ``knee`` (rad, 0 = straight)."""
    return math.sqrt(max(l_upper**2 + l_lower**2 + 2.0 * l_upper * l_lower * math.cos(knee), 0.0))


def stance_angles(l_upper: float, l_lower: float, height: float) -> tuple[float, float] | None:
    """Hip-pitch and knee angles (rad) that put the foot straight under the hip at ``height`` (m) below it.

    Returns ``None`` when no such pose exists (height not in ``(|l_u − l_l|, l_u + l_l)``). The knee is bent
    backward (negative angle), the Go2 convention.
    """
    if height <= abs(l_upper - l_lower) or height >= l_upper + l_lower:
        return None
    c = (height**2 - l_upper**2 - l_lower**2) / (2.0 * l_upper * l_lower)
    knee = -math.acos(min(1.0, max(-1.0, c)))
    px = -l_lower * math.sin(knee)
    pz = -l_upper - l_lower * math.cos(knee)
    hip_pitch = math.atan2(px, -pz)
    return hip_pitch, knee
