"""Planar leg kinematics shared by bounds, stance pose, robot description and controllers.

Conventions (SI, body frame x forward, y left, z up; Go2-style joint signs):

* A leg is hip-roll (axis +x) → hip-pitch (axis +y) → upper link of length ``l_upper`` along −z → knee (axis +y)
  → lower link of length ``l_lower`` along −z → foot. All joint angles 0 = leg straight down.
* Positive hip-pitch swings the knee backward (rotation about +y); knee angles are ≤ 0 (the shank folds
  forward under the thigh, the knee points backward, as on Unitree Go2).
* Legs are ordered FL, FR, RL, RR and joints leg-major: ``[FL_hr, FL_hp, FL_k, FR_hr, ...]``; the layout (leg and
  joint names, counts, array order) is :data:`glamdring_robot_quadruped.constants.QUADRUPED`. The two-link stance
  solution (:func:`glamdring_core.robot.design.stance_angles`) is the design plane's, shared by every family.
"""

from __future__ import annotations

import math

import numpy as np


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


