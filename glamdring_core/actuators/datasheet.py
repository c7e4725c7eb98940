"""The catalogue checked against its datasheets: which figures of each motor are published and which derived, and how
far the motor model lands from every published point of its torque–speed curve (``glamdring catalog check``).

A *published point* is a figure the model predicts from other figures, checked only where the figure itself was read
off a source (not in the entry's ``derived`` table) and not derived from the figures the model uses:

* ``peak_torque`` (N·m): the model's torque at rest, ``max_torque(0)`` — the lowest of the peak cap, the current limit
  and the voltage line at zero speed;
* ``no_load_speed`` (rad/s): the model's V/Kt_joint, where the voltage line reaches zero torque
  (:func:`glamdring_core.actuators.catalog.no_load_check`, with its listed per-unit exceptions);
* ``rated_torque`` (N·m): the model's continuous torque at rest, ``rated_torque_at(0)`` (the voltage line must allow
  the rated torque).

The catalogue holds no rated speed, rated current or efficiency map, so no point on those is checked; docs/actuators.md
says which entries' figures come from which source.
"""

from __future__ import annotations

from typing import Any

from glamdring_core.actuators.catalog import NO_LOAD_CHECK_EXCEPTIONS, NO_LOAD_CHECK_TOLERANCE, no_load_check
from glamdring_core.actuators.model import Actuator, Catalog

FIGURES: tuple[str, ...] = ("gear_ratio", "kt", "resistance", "voltage", "efficiency", "i_max", "peak_torque",
                            "rated_torque", "no_load_speed", "mass", "cost")
"""The numeric figures of a catalogue entry (SI, as :class:`~glamdring_core.actuators.model.Actuator` states)."""

POINT_TOLERANCE = NO_LOAD_CHECK_TOLERANCE
"""Relative error within which the model reproduces a published point: datasheets round their figures and quote
them at nominal conditions (bus voltage, winding temperature), and the no-load check's 15 % is the spread of the
units whose figures are all published."""


def _point(name: str, unit: str, published: float, model: float, tolerance: float, why: str = "") -> dict[str, Any]:
    err = model / published - 1.0
    out = {"point": name, "unit": unit, "published": published, "model": model, "rel_error": err,
           "tolerance": tolerance, "ok": abs(err) <= tolerance}
    if why:
        out["why"] = why
    return out


def published_points(a: Actuator, no_load: dict[str, Any]) -> list[dict[str, Any]]:
    """The published points of one actuator with the model's prediction and relative error (``no_load``: its row of
    :func:`~glamdring_core.actuators.catalog.no_load_check`)."""
    points = []
    if "peak_torque" not in a.derived:
        limits = [f for f in ("resistance", "i_max") if f in a.derived and ("R-STALL" in a.derived[f]
                                                                           or "I-PEAK" in a.derived[f])]
        why = f"true by construction: {', '.join(limits)} derived from the peak torque" if limits else ""
        points.append(_point("peak_torque", "N·m", a.peak_torque, a.stall_torque, POINT_TOLERANCE, why))
    if no_load["independent"]:
        why = NO_LOAD_CHECK_EXCEPTIONS.get(a.name, (0.0, ""))[1]
        points.append(_point("no_load_speed", "rad/s", a.no_load_speed, a.no_load_speed_model, no_load["bound"], why))
    if "rated_torque" not in a.derived:
        points.append(_point("rated_torque", "N·m", a.rated_torque, float(a.rated_torque_at(0.0)), POINT_TOLERANCE))
    return points


def datasheet_check(catalog: Catalog) -> list[dict[str, Any]]:
    """Per actuator: ``published`` (figure → value read off a source), ``derived`` (figure → the rule that gives it),
    ``sources``, ``points`` (:func:`published_points`) and ``ok`` (every point within its tolerance)."""
    no_load = {r["actuator"]: r for r in no_load_check(catalog)}
    rows = []
    for a in catalog:
        points = published_points(a, no_load[a.name])
        rows.append({"actuator": a.name, "vendor": a.vendor,
                     "published": {f: getattr(a, f) for f in FIGURES if f not in a.derived},
                     "derived": {f: a.derived[f] for f in FIGURES if f in a.derived},
                     "sources": list(a.sources), "points": points, "ok": all(p["ok"] for p in points)})
    return rows
