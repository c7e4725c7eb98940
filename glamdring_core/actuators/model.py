"""The actuator model: an :class:`Actuator` described by published figures, its torque–speed envelope and power
draw, and a :class:`Catalog` of them.

This module owns the library :math:`\\mathcal{A}` of the paper ("Design Space and Feasibility"): an :class:`Actuator`
is described by published electrical parameters (torque constant, resistance, bus voltage, gear ratio, efficiency,
current and torque limits) from which :meth:`Actuator.max_torque` gives the maximum joint torque at any joint speed.
The field schema (:data:`FIELD_RULES`, :func:`check_field`, :func:`cross_check`) is the one table used both by
:class:`Actuator`'s own validation and by the catalogue loader (:mod:`glamdring_core.actuators.catalog`); coverage and the
cheapest-cover assignment are in :mod:`glamdring_core.actuators.assignment`; :mod:`glamdring_core.actuators` re-exports all three.

Units: SI throughout — N·m, rad/s (at the joint unless named ``motor``), A, Ω, V, W, kg; cost in USD.
The derivation of the envelope, the power definition and the margin semantics are in ``docs/actuators.md``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import Any

import attrs
import numpy as np

from glamdring_core.base.errors import CatalogError, GlamdringError

#: The paper's safety margin on the logged operating points ("covers all logged operating points with a 15% safety
#: margin").
DEFAULT_MARGIN = 0.15


FAMILIES = ("qdd", "brushed_dc")
KT_SIDES = ("motor", "joint")
RESISTANCE_CONVENTIONS = ("phase", "line_to_line")


# ------------------------------------------------------------------------------------------------------------------
# field schema: one table used by the catalogue loader and by Actuator's own validation
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class _FieldRule:
    kind: str  # "float" | "str" | "choice" | "bool" | "sources" | "derived"
    allowed: str
    lo: float = 0.0
    hi: float = math.inf
    lo_open: bool = True
    choices: tuple[str, ...] = ()
    required: bool = True


def _num(lo: float, hi: float, unit: str, lo_open: bool = True) -> _FieldRule:
    left = "(" if lo_open else "["
    return _FieldRule("float", f"a number in {left}{lo:g}, {hi:g}] {unit}".rstrip(), lo=lo, hi=hi, lo_open=lo_open)


#: Every numeric field lies between a physical floor and a ceiling: a 10 g, 1 mN·m, 0.1 mΩ actuator is below any
#: real one, and a value such as ``mass = 1e-300`` would otherwise pass "positive" and break the dynamics.
FIELD_RULES: dict[str, _FieldRule] = {
    "name": _FieldRule("str", "a non-empty string, unique in the catalogue"),
    "vendor": _FieldRule("str", "a non-empty string"),
    "family": _FieldRule("choice", "one of qdd, brushed_dc", choices=FAMILIES),
    "gear_ratio": _num(0.1, 1000.0, "(output/motor)", lo_open=False),
    "kt": _num(1e-4, 100.0, "N·m/A", lo_open=False),
    "kt_side": _FieldRule("choice", "one of motor, joint", choices=KT_SIDES),
    "resistance": _num(1e-4, 1000.0, "Ω", lo_open=False),
    "resistance_convention": _FieldRule("choice", "one of phase, line_to_line", choices=RESISTANCE_CONVENTIONS),
    "voltage": _num(1.0, 1000.0, "V", lo_open=False),
    "efficiency": _num(0.0, 1.0, "(gearbox efficiency)"),
    "i_max": _num(0.01, 1000.0, "A", lo_open=False),
    "peak_torque": _num(1e-3, 10000.0, "N·m", lo_open=False),
    "rated_torque": _num(1e-3, 10000.0, "N·m", lo_open=False),
    "no_load_speed": _num(0.1, 10000.0, "rad/s", lo_open=False),
    "mass": _num(0.01, 100.0, "kg", lo_open=False),
    "cost": _num(0.0, 1.0e6, "USD", lo_open=False),
    "sources": _FieldRule("sources", "a non-empty list of source ids (from [sources]) or URLs"),
    "derived": _FieldRule("derived", "a table field = \"formula\" naming actuator fields", required=False),
    "regen": _FieldRule("bool", "true or false", required=False),
    "notes": _FieldRule("str", "a string", required=False),
}

_NUMERIC = tuple(k for k, r in FIELD_RULES.items() if r.kind == "float")


def did_you_mean(key: str, options: list[str]) -> str:
    close = difflib.get_close_matches(key, options, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_field(key: str, value: Any) -> tuple[Any, str | None]:
    """Type-check and range-check one actuator field; return (normalised value, problem or None)."""
    rule = FIELD_RULES[key]
    if rule.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return value, "expected a number"
        v = float(value)
        if not math.isfinite(v) or v > rule.hi or v < rule.lo or (rule.lo_open and v == rule.lo):
            return value, "out of range"
        return v, None
    if rule.kind == "str":
        if not isinstance(value, str):
            return value, "expected a string"
        if key != "notes" and not value.strip():
            return value, "empty string"
        return value, None
    if rule.kind == "choice":
        if not isinstance(value, str):
            return value, "expected a string"
        if value not in rule.choices:
            return value, "not an allowed value" + did_you_mean(value, list(rule.choices))
        return value, None
    if rule.kind == "bool":
        return (value, None) if isinstance(value, bool) else (value, "expected true or false")
    if rule.kind == "sources":
        if isinstance(value, (list, tuple)) and value and all(isinstance(s, str) and s.strip() for s in value):
            return tuple(value), None
        return value, "expected a non-empty list of non-empty strings"
    if rule.kind == "derived":
        if not isinstance(value, Mapping):
            return value, "expected a table"
        for k, v in value.items():
            if k not in FIELD_RULES or k in ("name", "sources", "derived"):
                return value, f"unknown field {k!r}" + did_you_mean(k, list(_NUMERIC))
            if not isinstance(v, str) or not v.strip():
                return value, f"derived.{k} must be a non-empty string stating the formula"
        return dict(value), None
    raise AssertionError(rule.kind)  # pragma: no cover


def cross_check(a: Mapping[str, Any]) -> tuple[str, str, str] | None:
    """Cross-field rules; return (field, problem, allowed) or None."""
    if a["rated_torque"] > a["peak_torque"]:
        return "rated_torque", "rated torque above peak torque", f"a number ≤ peak_torque = {a['peak_torque']:g} N·m"
    if a["family"] == "brushed_dc" and a["resistance_convention"] != "line_to_line":
        return ("resistance_convention", "a brushed DC motor has one winding between two terminals",
                "line_to_line (the terminal resistance) for family brushed_dc")
    return None


# ------------------------------------------------------------------------------------------------------------------
# Actuator
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class Actuator:
    """One actuator of a catalogue, described by published figures (see ``docs/actuators.md``).

    The torque–speed envelope is that of a DC machine behind a gearbox,
    ``V = R·I + Kt·N·ω`` (motor side), joint torque ``τ = N·η·Kt·I``, capped by the current limit and the peak
    (gearbox) torque.
    """

    name: str
    """Catalogue name (unique in its catalogue), e.g. ``"GO-M8010-6"``."""
    vendor: str
    """Manufacturer."""
    family: str
    """``"qdd"`` (quasi-direct-drive BLDC module) or ``"brushed_dc"`` (brushed DC servo)."""
    gear_ratio: float
    """Gear ratio N = motor speed / joint speed (> 0)."""
    kt: float
    """Torque constant in N·m/A, motor side or joint side as :attr:`kt_side` says (SI: equals the back-EMF constant)."""
    kt_side: str
    """``"motor"`` (per motor-shaft N·m) or ``"joint"`` (= N·Kt_motor, per joint N·m, efficiency not included)."""
    resistance: float
    """Winding resistance in Ω, as :attr:`resistance_convention` says."""
    resistance_convention: str
    """``"phase"`` (per-phase, wye) or ``"line_to_line"`` (between two terminals = 2·phase for wye; brushed: terminal)."""
    voltage: float
    """Bus voltage V the envelope is computed for."""
    efficiency: float
    """Gearbox efficiency η in (0, 1]: joint torque = N·η·Kt_motor·I."""
    i_max: float
    """Current limit in A, in the same current basis as :attr:`kt` (A_rms where kt is per A_rms)."""
    peak_torque: float
    """Peak joint torque in N·m (gearbox / datasheet cap)."""
    rated_torque: float
    """Continuous (rated) joint torque in N·m."""
    no_load_speed: float
    """Datasheet no-load joint speed in rad/s (a check on the model's V/Kt_joint, see :func:`no_load_check`)."""
    mass: float
    """Mass in kg."""
    cost: float
    """Unit cost in USD (basis in the catalogue's ``derived`` table where not a list price)."""
    sources: tuple[str, ...] = attrs.field(converter=tuple)
    """Source ids or URLs backing the figures."""
    derived: dict[str, str] = attrs.field(factory=dict, converter=dict, hash=False)
    """Field → formula for every figure derived from published ones (not read off a datasheet)."""
    regen: bool = False
    """Whether negative mechanical power (braking) is recovered into the bus (default: dissipated, counts as 0)."""
    notes: str = ""
    """Free text: why the unit is in the catalogue, caveats."""

    def __attrs_post_init__(self) -> None:
        values = attrs.asdict(self, recurse=False)
        for key in FIELD_RULES:
            _, problem = check_field(key, values[key])
            if problem:
                raise CatalogError(f"<actuator {self.name!r}>", key, values[key], FIELD_RULES[key].allowed, problem)
        bad = cross_check(values)
        if bad:
            raise CatalogError(f"<actuator {self.name!r}>", bad[0], values[bad[0]], bad[2], bad[1])

    # -- derived constants ------------------------------------------------------------------------------------------

    @property
    def kt_joint(self) -> float:
        """Joint-side torque constant N·Kt_motor in N·m/A (before gearbox efficiency)."""
        return self.kt if self.kt_side == "joint" else self.kt * self.gear_ratio

    @property
    def kt_motor(self) -> float:
        """Motor-side torque constant in N·m/A (= back-EMF constant in V·s/rad)."""
        return self.kt if self.kt_side == "motor" else self.kt / self.gear_ratio

    @property
    def terminal_resistance(self) -> float:
        """Resistance of the DC-equivalent circuit in Ω: line-to-line (2·phase for a wye winding)."""
        return self.resistance if self.resistance_convention == "line_to_line" else 2.0 * self.resistance

    @property
    def no_load_speed_model(self) -> float:
        """Model no-load joint speed V/Kt_joint in rad/s: where the voltage-limited torque reaches zero."""
        return self.voltage / self.kt_joint

    @property
    def current_limited_torque(self) -> float:
        """N·η·Kt_motor·I_max in N·m."""
        return self.efficiency * self.kt_joint * self.i_max

    @property
    def stall_torque(self) -> float:
        """Maximum joint torque at rest, ``max_torque(0)``, in N·m."""
        return float(self.max_torque(0.0))

    # -- envelope ---------------------------------------------------------------------------------------------------

    def voltage_limited_torque(self, omega: Any) -> Any:
        """τ_V(ω) = N·η·Kt·(V − Kt·N·|ω|)/R (Kt motor side, R terminal), unclipped, in N·m; ``omega`` in rad/s."""
        w = np.abs(np.asarray(omega, dtype=float))
        return self.efficiency * self.kt_joint * (self.voltage - self.kt_joint * w) / self.terminal_resistance

    def max_torque(self, omega: Any) -> Any:
        """Maximum joint torque (N·m) at joint speed(s) ``omega`` (rad/s, sign ignored), vectorised.

        ``min(τ_peak, N·η·Kt·I_max, N·η·Kt·(V − Kt·N·|ω|)/R)``, and 0 at and beyond the model no-load speed V/Kt_joint.
        Returns a float for a scalar input, else an array of ``omega``'s shape.
        """
        w = np.abs(np.asarray(omega, dtype=float))
        tau = np.minimum(min(self.peak_torque, self.current_limited_torque), self.voltage_limited_torque(w))
        tau = np.where(w >= self.no_load_speed_model, 0.0, np.maximum(tau, 0.0))
        return float(tau) if np.ndim(omega) == 0 else tau

    def rated_torque_at(self, omega: Any) -> Any:
        """Continuous joint torque limit (N·m) at ``omega`` (rad/s): ``min(rated_torque, τ_V(|ω|))`` ≥ 0, vectorised."""
        w = np.abs(np.asarray(omega, dtype=float))
        tau = np.where(w >= self.no_load_speed_model, 0.0,
                       np.maximum(np.minimum(self.rated_torque, self.voltage_limited_torque(w)), 0.0))
        return float(tau) if np.ndim(omega) == 0 else tau

    # -- electrical side --------------------------------------------------------------------------------------------

    def current(self, tau: Any) -> Any:
        """Winding current (A, basis of :attr:`kt`) for joint torque(s) ``tau`` (N·m): I = |τ|/(N·η·Kt_motor)."""
        i = np.abs(np.asarray(tau, dtype=float)) / (self.efficiency * self.kt_joint)
        return float(i) if np.ndim(tau) == 0 else i

    def electrical_power(self, tau: Any, omega: Any) -> Any:
        """Electrical power (W) drawn by this actuator at joint torque ``tau`` (N·m) and speed ``omega`` (rad/s).

        ``P = τ·ω/η + I²·R`` with ``I = |τ|/(N·η·Kt_motor)`` and R the terminal resistance: the back-EMF power
        ``Kt·N·ω·I`` (shaft power including the gearbox loss) plus copper loss. This is ``V·I`` on the envelope's
        circuit, so it is consistent with :meth:`max_torque`. When ``τ·ω < 0`` (the joint brakes) the mechanical term
        is negative; it is counted as 0 (dissipated, not recovered) unless the catalogue entry sets ``regen = true``.
        Copper loss is always paid. Vectorised (broadcasts ``tau`` with ``omega``); float for scalar inputs.
        This is P_j of the power budget and the P of the cost of transport.
        """
        t = np.asarray(tau, dtype=float)
        w = np.asarray(omega, dtype=float)
        mech = t * w / self.efficiency
        if not self.regen:
            mech = np.maximum(mech, 0.0)
        i = np.abs(t) / (self.efficiency * self.kt_joint)
        p = mech + i * i * self.terminal_resistance
        return float(p) if np.ndim(p) == 0 else p

    def to_dict(self) -> dict[str, Any]:
        """Every field (JSON-ready) plus the model constants under ``"model"``."""
        d = attrs.asdict(self, recurse=False)
        d["sources"] = list(self.sources)
        d["derived"] = dict(self.derived)
        d["model"] = {
            "kt_joint": self.kt_joint,
            "kt_motor": self.kt_motor,
            "terminal_resistance": self.terminal_resistance,
            "current_limited_torque": self.current_limited_torque,
            "stall_torque": self.stall_torque,
            "no_load_speed_model": self.no_load_speed_model,
        }
        return d


# ------------------------------------------------------------------------------------------------------------------
# Catalog
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class Catalog:
    """A named, ordered collection of actuators with unique names."""

    name: str
    """Catalogue name (the registered name when loaded from a plugin)."""
    actuators: tuple[Actuator, ...] = attrs.field(converter=lambda a: tuple(a))
    """The actuators, in file order."""
    source: str = ""
    """Where it was loaded from (file path or resource), for messages."""
    description: str = ""
    """One line about the catalogue."""

    def __attrs_post_init__(self) -> None:
        if not self.actuators:
            raise GlamdringError(f"catalogue {self.name!r} has no actuators")
        seen: set[str] = set()
        for a in self.actuators:
            if a.name in seen:
                raise GlamdringError(f"catalogue {self.name!r}: duplicate actuator name {a.name!r}")
            seen.add(a.name)

    def names(self) -> list[str]:
        """Actuator names in catalogue order."""
        return [a.name for a in self.actuators]

    def get(self, name: str) -> Actuator:
        """The actuator called ``name``; an unknown name raises :class:`GlamdringError` listing the names."""
        for a in self.actuators:
            if a.name == name:
                return a
        raise GlamdringError(
            f"unknown actuator {name!r} in catalogue {self.name!r}{did_you_mean(name, self.names())}. "
            f"Available: {', '.join(self.names())}"
        )

    def strongest(self) -> Actuator:
        """The actuator with the largest stall torque (ties: first in file order)."""
        return max(self.actuators, key=lambda a: a.stall_torque)

    def lightest(self) -> Actuator:
        """The actuator with the smallest mass (ties: first in file order)."""
        return min(self.actuators, key=lambda a: a.mass)

    def __iter__(self):
        return iter(self.actuators)

    def __len__(self) -> int:
        return len(self.actuators)
