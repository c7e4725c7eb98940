"""Motor heating: RMS torque against the continuous rating, and a two-node thermal model of each actuator.

The peak envelope (:mod:`glamdring_core.actuators.assignment`) asks whether a motor *can* produce each logged torque; this
module asks whether it can keep doing so. The heat source is copper loss, ``P = I²R`` with ``I = |τ|/(η·Kt_joint)``,
so over a periodic gait its mean is set by the mean squared joint torque ``τ²`` the evaluation logs per actuator
(``VariantMetrics.joint_stats["tau_sq"]``): the RMS torque.

Two nodes, winding (w) and housing (h), in °C::

    C_w dT_w/dt = P − (T_w − T_h)/R_wh
    C_h dT_h/dt = (T_w − T_h)/R_wh − (T_h − T_a)/R_ha

From the catalogue: the continuous (rated) torque is, by the definition of a continuous rating (IEC 60034-1 duty
S1), the torque whose copper loss holds the winding at its limit in steady state, so ``R_wh + R_ha =
(T_max − T_a) / P(τ_rated)``. The catalogues publish no thermal resistances or time constants for these modules, so
the split and the time constants are the documented defaults below (docs/actuators.md § heating), typical of small
brushless motors; a third-party entry cannot override them yet.

A design is thermally feasible for a mission of ``mission_seconds`` when no winding, started at ambient, reaches
``T_max`` within it under the gait's mean copper loss; for a continuous mission (None) that is RMS torque ≤ rated
torque on every actuator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

AMBIENT_C = 25.0
"""Ambient (and initial) temperature (°C): the rating temperature of motor datasheets."""
WINDING_MAX_C = 100.0
"""Winding temperature limit (°C): the over-temperature cut-off quasi-direct-drive modules ship with is 80–120 °C;
100 °C sits inside it, below class-B insulation's 130 °C."""
WINDING_SHARE = 0.3
"""R_wh / (R_wh + R_ha): the winding-to-housing share of the total thermal resistance (small brushless motors:
0.2–0.4, the rest is the housing's convection to ambient)."""
TAU_WINDING_S = 30.0
"""Winding thermal time constant R_wh·C_w (s): tens of seconds for a winding of a few hundred grams of copper."""
TAU_HOUSING_S = 900.0
"""Housing thermal time constant R_ha·C_h (s): a quarter of an hour for a module of about a kilogram."""


def copper_loss(actuator: Any, tau_sq: Any) -> Any:
    """Copper loss (W) of ``actuator`` at mean squared joint torque ``tau_sq`` (N²·m²): ``τ²·R/(η·Kt_joint)²``."""
    return np.asarray(tau_sq, dtype=float) * actuator.terminal_resistance / (actuator.efficiency
                                                                            * actuator.kt_joint) ** 2


@attrs.frozen
class ThermalModel:
    """The two-node model of one actuator: resistances in K/W, capacities in J/K, temperatures in °C."""

    r_wh: float
    r_ha: float
    c_w: float
    c_h: float
    ambient: float = AMBIENT_C
    t_max: float = WINDING_MAX_C

    @classmethod
    def from_actuator(cls, actuator: Any) -> ThermalModel:
        """The model whose steady winding temperature at the rated torque is the limit (module docstring)."""
        r_total = (WINDING_MAX_C - AMBIENT_C) / float(copper_loss(actuator, actuator.rated_torque ** 2))
        r_wh, r_ha = WINDING_SHARE * r_total, (1.0 - WINDING_SHARE) * r_total
        return cls(r_wh, r_ha, TAU_WINDING_S / r_wh, TAU_HOUSING_S / r_ha)

    def steady_winding(self, power: float) -> float:
        """Steady winding temperature (°C) under a constant loss ``power`` (W)."""
        return self.ambient + power * (self.r_wh + self.r_ha)

    def _matrices(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.array([[-1.0 / (self.r_wh * self.c_w), 1.0 / (self.r_wh * self.c_w)],
                      [1.0 / (self.r_wh * self.c_h), -1.0 / (self.r_wh * self.c_h) - 1.0 / (self.r_ha * self.c_h)]])
        b = np.array([1.0 / self.c_w, 0.0])
        return a, b

    def winding_at(self, power: float, t: float) -> float:
        """Winding temperature (°C) ``t`` s after a constant loss ``power`` (W) starts, both nodes at ambient."""

        a, b = self._matrices()
        rise_ss = -np.linalg.solve(a, b * power)  # steady rise above ambient of (winding, housing)
        rise = rise_ss - expm(a * t) @ rise_ss
        return float(self.ambient + rise[0])

    def time_to_limit(self, power: float) -> float:
        """Seconds until the winding reaches ``t_max`` under a constant loss ``power`` (W); inf if it never does."""

        if self.steady_winding(power) <= self.t_max:
            return math.inf
        hi = 1.0
        while self.winding_at(power, hi) < self.t_max:
            hi *= 2.0
        return float(brentq(lambda t: self.winding_at(power, t) - self.t_max, 0.0, hi, xtol=1e-3))


def thermal_margins(tau_sq: Sequence[float], actuators: Mapping[str, Any], joint_of: Sequence[str],
                    mission_seconds: float | None = None) -> list[dict[str, Any]]:
    """Per actuator (``tau_sq`` and ``joint_of`` leg-major, one entry each): joint type, motor, RMS torque (N·m),
    rated torque (N·m), copper loss (W), steady winding temperature (°C), seconds to the winding limit (inf: never)
    and ``ok`` for a mission of ``mission_seconds`` (None: continuous)."""
    rows = []
    for tsq, joint in zip(tau_sq, joint_of, strict=True):
        act = actuators[joint]
        model = ThermalModel.from_actuator(act)
        p = float(copper_loss(act, tsq))
        t_hot = model.time_to_limit(p)
        ok = t_hot == math.inf if mission_seconds is None else t_hot >= mission_seconds
        rows.append({"joint": joint, "actuator": act.name, "tau_rms": math.sqrt(max(float(tsq), 0.0)),
                     "rated_torque": act.rated_torque, "copper_loss": p, "steady_winding": model.steady_winding(p),
                     "time_to_limit": t_hot, "ok": bool(ok)})
    return rows
