"""Actuators, their torque–speed envelopes and power draw, catalogues of them, and motor assignment.

This module owns the library :math:`\\mathcal{A}` of the paper ("Design Space and Feasibility"): an :class:`Actuator`
is described by published electrical parameters (torque constant, resistance, bus voltage, gear ratio, efficiency,
current and torque limits) from which :meth:`Actuator.max_torque` gives the maximum joint torque at any joint speed;
:func:`covers` and :func:`assign` implement ``Covers(a, E[j], margin)`` and the cheapest-cover assignment of
Algorithm 1. Catalogues are TOML files (``catalogs/default.toml``) registered by plugins; :func:`load_catalog_file`
validates every field and reports the file, the field, the value and what is allowed.

Units: SI throughout — N·m, rad/s (at the joint unless named ``motor``), A, Ω, V, W, kg; cost in USD.
The derivation of the envelope, the power definition and the margin semantics are in ``docs/actuators.md``.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.errors import CatalogError, GlamdringError
from glamdring_core.kinematics import JOINT_TYPES  # joint types that receive one actuator each

#: The paper's safety margin on the logged operating points ("covers all logged operating points with a 15% safety
#: margin").
DEFAULT_MARGIN = 0.15


#: Tolerance of the consistency check "V/Kt_joint predicts the datasheet no-load speed" (docs/actuator_sources.md: ~15 %). Not a
#: model parameter: it only flags catalogue entries whose figures disagree with each other.
NO_LOAD_CHECK_TOLERANCE = 0.15

#: Units of the default catalogue whose datasheet no-load speed disagrees with V/Kt_joint by more than the tolerance:
#: name → (bound on the relative error, reason). Documented in docs/actuators.md; a test keeps this list honest.
NO_LOAD_CHECK_EXCEPTIONS: dict[str, tuple[float, str]] = {
    "AK80-6": (0.20, "nominal Kt 0.091 N·m/A predicts +15.1 %; T-Motor's measured q-axis Kt of the same motor family "
                     "(0.115) is higher, i.e. the nominal figure understates the back-EMF constant"),
    "AK10-9": (0.30, "published Kt 0.16 N·m/A predicts −28 % at both 24 V and 48 V; the published no-load speeds imply "
                     "Kt ≈ 0.115 N·m/A (≈ 0.16/√2: the two figures use different current bases)"),
    "MX-106": (0.20, "bam-identified Kt 2.19 N·m/A predicts +16.3 % against ROBOTIS' 45 rpm at 12 V"),
}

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
_RULES: dict[str, _FieldRule] = {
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

_NUMERIC = tuple(k for k, r in _RULES.items() if r.kind == "float")


def _did_you_mean(key: str, options: list[str]) -> str:
    close = difflib.get_close_matches(key, options, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_value(key: str, value: Any) -> tuple[Any, str | None]:
    """Type-check and range-check one actuator field; return (normalised value, problem or None)."""
    rule = _RULES[key]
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
            return value, "not an allowed value" + _did_you_mean(value, list(rule.choices))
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
            if k not in _RULES or k in ("name", "sources", "derived"):
                return value, f"unknown field {k!r}" + _did_you_mean(k, list(_NUMERIC))
            if not isinstance(v, str) or not v.strip():
                return value, f"derived.{k} must be a non-empty string stating the formula"
        return dict(value), None
    raise AssertionError(rule.kind)  # pragma: no cover


def _cross_check(a: Mapping[str, Any]) -> tuple[str, str, str] | None:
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
        for key in _RULES:
            _, problem = _check_value(key, values[key])
            if problem:
                raise CatalogError(f"<actuator {self.name!r}>", key, values[key], _RULES[key].allowed, problem)
        bad = _cross_check(values)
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
            f"unknown actuator {name!r} in catalogue {self.name!r}{_did_you_mean(name, self.names())}. "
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


# ------------------------------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------------------------------

_TOP_KEYS = ("catalog", "sources", "actuators")
_CATALOG_KEYS = ("name", "description")


def _toml_line(exc: tomllib.TOMLDecodeError) -> int | None:
    lineno = getattr(exc, "lineno", None)
    if lineno:
        return int(lineno)
    import re

    m = re.search(r"line (\d+)", str(exc))
    return int(m.group(1)) if m else None


def _read_text(path: Any) -> tuple[str, str]:
    """Return (display name, text) for a filesystem path or an ``importlib.resources`` Traversable."""
    display = str(path)
    try:
        if isinstance(path, (str, os.PathLike)):
            from glamdring_core.inputs import read_limited

            return display, read_limited(path).decode("utf-8")
        return display, path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CatalogError(display, "<file>", display, "an existing catalogue TOML file", "file not found") from None
    except OSError as exc:
        raise CatalogError(display, "<file>", display, "a readable UTF-8 TOML file",
                           f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise CatalogError(display, "<file>", "<binary>", "a readable UTF-8 TOML file", "not UTF-8 text") from None


def catalog_from_dict(data: Mapping[str, Any], file: str = "<catalog>", name: str | None = None) -> Catalog:
    """Validate a parsed catalogue document and build a :class:`Catalog`; raise :class:`CatalogError` on the first
    problem, naming ``file``, the field (``actuators[3].gear_ratio``), the value and what is allowed.

    :param name: catalogue name to use instead of ``[catalog].name`` (the registered name).
    """
    for key, value in data.items():
        if key not in _TOP_KEYS:
            raise CatalogError(file, key, value, "top-level keys " + ", ".join(_TOP_KEYS),
                               "unknown key" + _did_you_mean(key, list(_TOP_KEYS)))
    meta = data.get("catalog", {})
    if not isinstance(meta, Mapping):
        raise CatalogError(file, "catalog", meta, "a table [catalog] with name, description", "expected a table")
    for key, value in meta.items():
        if key not in _CATALOG_KEYS:
            raise CatalogError(file, f"catalog.{key}", value, "keys " + ", ".join(_CATALOG_KEYS),
                               "unknown key" + _did_you_mean(key, list(_CATALOG_KEYS)))
        if not isinstance(value, str):
            raise CatalogError(file, f"catalog.{key}", value, "a string", "expected a string")
    source_ids = data.get("sources")
    if source_ids is not None:
        if not isinstance(source_ids, Mapping) or not all(isinstance(v, str) for v in source_ids.values()):
            raise CatalogError(file, "sources", source_ids, "a table id = \"description or URL\"", "expected a table of strings")
    entries = data.get("actuators")
    if not isinstance(entries, list) or not entries:
        raise CatalogError(file, "actuators", entries, "a non-empty array of tables [[actuators]]",
                           "missing" if entries is None else "expected a non-empty array of tables")
    actuators: list[Actuator] = []
    first_index: dict[str, int] = {}
    for i, entry in enumerate(entries):
        actuators.append(_actuator_from_dict(entry, i, file, source_ids, first_index))
    cat_name = name or meta.get("name") or Path(file).stem
    return Catalog(cat_name, tuple(actuators), source=file, description=meta.get("description", ""))


def _actuator_from_dict(entry: Any, i: int, file: str, source_ids: Mapping[str, str] | None,
                        first_index: dict[str, int]) -> Actuator:
    base = f"actuators[{i}]"
    if not isinstance(entry, Mapping):
        raise CatalogError(file, base, entry, "a table of actuator fields", "expected a table")
    label = f" (actuator {entry['name']!r})" if isinstance(entry.get("name"), str) else ""
    for key, value in entry.items():
        if key not in _RULES:
            raise CatalogError(file, f"{base}.{key}", value, "keys " + ", ".join(_RULES),
                               "unknown key" + _did_you_mean(key, list(_RULES)) + label)
    values: dict[str, Any] = {}
    for key, rule in _RULES.items():
        if key not in entry:
            if rule.required:
                raise CatalogError(file, f"{base}.{key}", None, rule.allowed, "missing required key" + label)
            continue
        v, problem = _check_value(key, entry[key])
        if problem:
            raise CatalogError(file, f"{base}.{key}", entry[key], rule.allowed, problem + label)
        values[key] = v
    if values["name"] in first_index:
        j = first_index[values["name"]]
        raise CatalogError(file, f"{base}.name", values["name"], "a name not used by another actuator",
                           f"duplicate name (already used by actuators[{j}])")
    first_index[values["name"]] = i
    if source_ids is not None:
        for s in values["sources"]:
            if s not in source_ids and "://" not in s:
                raise CatalogError(file, f"{base}.sources", list(values["sources"]),
                                   "ids defined in [sources] (" + ", ".join(source_ids) + ") or URLs",
                                   f"unknown source id {s!r}" + _did_you_mean(s, list(source_ids)) + label)
    bad = _cross_check(values)
    if bad:
        raise CatalogError(file, f"{base}.{bad[0]}", values[bad[0]], bad[2], bad[1] + label)
    return Actuator(**values)


def load_catalog_file(path: Any, name: str | None = None) -> Catalog:
    """Load and validate a catalogue TOML file (a path or an ``importlib.resources`` Traversable).

    A TOML syntax error is a :class:`CatalogError` naming the file and line; a bad field names ``actuators[i].field``.
    """
    display, text = _read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = _toml_line(exc)
        where = f"line {line}" if line else "<toml>"
        raise CatalogError(display, where, None, "valid TOML", f"TOML syntax error: {exc}") from None
    except RecursionError:
        raise CatalogError(display, "<toml>", "<nested>", "valid TOML of a few levels", "nested too deeply") from None
    return catalog_from_dict(data, file=display, name=name)


def _is_path_like(name_or_path: Any) -> bool:
    if isinstance(name_or_path, os.PathLike):
        return True
    return isinstance(name_or_path, str) and (name_or_path.endswith(".toml") or os.sep in name_or_path)


def load_catalog(name_or_path: Any) -> Catalog:
    """A catalogue by registered name (``glamdring catalog list``) or by path to a ``.toml`` file.

    A registered source may be a path/Traversable to a TOML file or a ready :class:`Catalog`. An unknown name raises
    the registry's :class:`~glamdring_core.errors.UnknownPluginError` listing the registered catalogues.
    """
    if isinstance(name_or_path, Catalog):
        return name_or_path
    if _is_path_like(name_or_path):
        return load_catalog_file(name_or_path)
    from glamdring_core.plugins import registry

    source = registry("catalog").get(name_or_path)
    return _from_source(name_or_path, source)


def _from_source(name: str, source: Any) -> Catalog:
    if isinstance(source, Catalog):
        return source
    if isinstance(source, (str, os.PathLike)) or hasattr(source, "read_text"):
        return load_catalog_file(source, name=name)
    raise GlamdringError(f"catalogue {name!r} is registered as {source!r}: expected a TOML path or a Catalog")


def list_catalogs() -> dict[str, Catalog]:
    """Every registered catalogue, loaded: name → :class:`Catalog`."""
    from glamdring_core.plugins import registry

    return {entry.name: _from_source(entry.name, entry.obj) for entry in registry("catalog")}


# ------------------------------------------------------------------------------------------------------------------
# coverage and assignment
# ------------------------------------------------------------------------------------------------------------------


def as_points(points: Any, what: str = "points") -> np.ndarray:
    """Operating points as an (n, 2) float array of (|q̇| rad/s, |τ| N·m); signs are dropped. Raises on bad shape/NaN."""
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise GlamdringError(f"{what}: expected an (n, 2) array of (|q̇| rad/s, |τ| N·m) numbers") from None
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GlamdringError(f"{what}: expected an (n, 2) array of (|q̇| rad/s, |τ| N·m) points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GlamdringError(f"{what}: operating points must be finite numbers")
    return np.abs(arr)


def demand_ratios(actuator: Actuator, points: Any) -> np.ndarray:
    """Per point: max(|τ|/τ_max(|q̇|), |q̇|/ω₀), with ω₀ = V/Kt_joint; |τ|>0 where τ_max=0 gives ∞, |τ|=0 gives 0."""
    p = as_points(points)
    if len(p) == 0:
        return np.zeros(0)
    speed, tau = p[:, 0], p[:, 1]
    available = actuator.max_torque(speed)
    with np.errstate(divide="ignore", invalid="ignore"):
        torque_ratio = np.where(tau > 0, tau / available, 0.0)
    torque_ratio = np.where((tau > 0) & (available <= 0), np.inf, torque_ratio)
    return np.maximum(torque_ratio, speed / actuator.no_load_speed_model)


def coverage_ratio(actuator: Actuator, points: Any) -> float:
    """Worst demand/available over the points (0 for no points): ≤ 1/(1+margin) means :func:`covers`."""
    r = demand_ratios(actuator, points)
    return float(r.max()) if len(r) else 0.0


def covers(actuator: Actuator, points: Any, margin: float = DEFAULT_MARGIN) -> bool:
    """Whether the actuator covers every operating point with the safety margin.

    A point (|q̇|, |τ|) is covered when ``|τ|·(1+margin) ≤ τ_max(|q̇|)`` (torque demand inflated by the margin, the
    envelope read at the logged speed) and ``|q̇|·(1+margin) ≤ V/Kt_joint`` (the same margin on speed, so a
    near-zero-torque point cannot sit at the no-load speed). Equivalently ``coverage_ratio·(1+margin) ≤ 1``.
    """
    _check_margin(margin)
    return coverage_ratio(actuator, points) * (1.0 + margin) <= 1.0


def _check_margin(margin: float) -> None:
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 10.0):
        raise GlamdringError(f"margin = {margin!r}: expected a number in [0, 10) (0.15 = 15 %)")


def torque_headroom(actuator: Actuator, points: Any) -> float:
    """min over loaded points of τ_max(|q̇|)/|τ| (∞ when no point carries torque): the payload-margin reserve."""
    p = as_points(points)
    loaded = p[p[:, 1] > 0] if len(p) else p
    if len(loaded) == 0:
        return math.inf
    return float(np.min(actuator.max_torque(loaded[:, 0]) / loaded[:, 1]))


@attrs.frozen
class Assignment:
    """Result of :func:`assign`: one catalogue actuator name (or None) per joint type."""

    actuators: dict[str, str | None] = attrs.field(hash=False)
    """Joint type → chosen actuator name, ``None`` where no catalogue motor covers the joint."""
    messages: list[str] = attrs.field(hash=False)
    """One line per uncovered joint type, saying how far the best motor is from covering it."""
    ratios: dict[str, float] = attrs.field(factory=dict, hash=False)
    """Joint type → coverage ratio of the chosen (or, if none, the best) actuator."""
    binding: dict[str, tuple[float, float]] = attrs.field(factory=dict, hash=False)
    """Uncovered joint type → its binding operating point (|q̇| rad/s, |τ| N·m): the one farthest outside the
    best motor's envelope, as named in its message."""

    @property
    def ok(self) -> bool:
        """True when every joint type got an actuator."""
        return all(v is not None for v in self.actuators.values())

    def names(self) -> dict[str, str]:
        """Joint type → chosen actuator name; raises ValueError when a joint type is uncovered (``not ok``)."""
        if not self.ok:
            raise ValueError("no complete motor assignment: " + "; ".join(self.messages))
        return {j: str(n) for j, n in self.actuators.items()}


def assign(points_by_joint: Mapping[str, Any], catalog: Catalog, margin: float = DEFAULT_MARGIN) -> Assignment:
    """Per joint type, the lowest-cost actuator that :func:`covers` its points (ties: lighter, then file order).

    :param points_by_joint: joint type (``hip_roll``, ``hip_pitch``, ``knee``) → (n, 2) points (|q̇| rad/s, |τ| N·m).
        An empty point set is covered by the cheapest motor.
    """
    _check_margin(margin)
    unknown = [j for j in points_by_joint if j not in JOINT_TYPES]
    if unknown:
        raise GlamdringError(f"unknown joint type {unknown[0]!r}{_did_you_mean(unknown[0], list(JOINT_TYPES))}; "
                             f"expected {', '.join(JOINT_TYPES)}")
    order = sorted(range(len(catalog.actuators)),
                   key=lambda k: (catalog.actuators[k].cost, catalog.actuators[k].mass, k))
    ranked = [catalog.actuators[k] for k in order]
    chosen: dict[str, str | None] = {}
    ratios: dict[str, float] = {}
    messages: list[str] = []
    binding: dict[str, tuple[float, float]] = {}
    for joint in (j for j in JOINT_TYPES if j in points_by_joint):  # messages in JOINT_TYPES order
        p = as_points(points_by_joint[joint], what=f"points for {joint}")
        r = {a.name: coverage_ratio(a, p) for a in ranked}
        pick = next((a for a in ranked if r[a.name] * (1.0 + margin) <= 1.0), None)
        if pick is not None:
            chosen[joint], ratios[joint] = pick.name, r[pick.name]
            continue
        best = min(ranked, key=lambda a: (r[a.name], -a.no_load_speed_model, a.cost))  # all-inf ties → fastest
        chosen[joint], ratios[joint] = None, r[best.name]
        messages.append(_infeasible_message(joint, p, best, margin))
        if len(p):
            speed, tau = p[int(np.argmax(demand_ratios(best, p)))]
            binding[joint] = (float(speed), float(tau))
    return Assignment(chosen, messages, ratios, binding)


def _infeasible_message(joint: str, points: np.ndarray, best: Actuator, margin: float) -> str:
    k = int(np.argmax(demand_ratios(best, points)))
    speed, tau = points[k]
    avail = best.max_torque(speed)
    ratio = coverage_ratio(best, points)
    if not np.isfinite(ratio):
        return (
            f"no catalogue motor covers joint {joint}: demand {tau:.1f} N·m at {speed:.1f} rad/s is beyond the "
            f"speed of every unit (fastest no-load with {margin:.0%} margin: {best.name}, "
            f"{best.no_load_speed_model / (1 + margin):.1f} rad/s)"
        )
    return (
        f"no catalogue motor covers joint {joint}: peak demand {tau:.1f} N·m at {speed:.1f} rad/s vs best available "
        f"{best.name} ({avail:.1f} N·m at that speed, no-load {best.no_load_speed_model:.1f} rad/s; "
        f"demand/available {ratio:.2f} > {1 / (1 + margin):.2f} allowed with {margin:.0%} margin)"
    )


# ------------------------------------------------------------------------------------------------------------------
# consistency check of the published figures
# ------------------------------------------------------------------------------------------------------------------


def no_load_check(catalog: Catalog) -> list[dict[str, Any]]:
    """Per actuator: model no-load V/Kt_joint vs datasheet no-load speed (rad/s) and their relative error.

    ``independent`` is False where the datasheet figure or Kt was itself derived from the other (the check is then
    true by construction). ``ok`` applies :data:`NO_LOAD_CHECK_TOLERANCE` or the unit's listed exception bound.
    """
    rows = []
    for a in catalog:
        err = a.no_load_speed_model / a.no_load_speed - 1.0
        independent = "no_load_speed" not in a.derived or a.derived["no_load_speed"].startswith("unit conversion")
        independent = independent and "kt" not in a.derived
        bound = NO_LOAD_CHECK_EXCEPTIONS.get(a.name, (NO_LOAD_CHECK_TOLERANCE, ""))[0]
        rows.append({
            "actuator": a.name,
            "model": a.no_load_speed_model,
            "datasheet": a.no_load_speed,
            "rel_error": err,
            "independent": independent,
            "bound": bound,
            "ok": (not independent) or abs(err) <= bound,
        })
    return rows
