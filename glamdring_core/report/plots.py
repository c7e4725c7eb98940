"""Plots of a synthesis, written next to ``result.json`` (PNG; PDF or SVG for a path with that suffix) or returned as
matplotlib ``Figure`` objects (``path=None``). No matplotlib backend is chosen anywhere in glamdring.

* ``envelopes.png`` — per joint type, every variant's logged operating points (|q̇|, max|τ|) over the torque–speed
  envelope of its own assigned motor (solid, same colour) and the same envelope shrunk by the margin (dashed).
* ``variants.png`` — mean velocity per variant against the band [v_min, v_max], and max per-actuator power against
  P_max; feasible variants coloured, the selected one starred.
* ``gait.png`` — the selected design's oscillator outputs x_i(t) per leg and the resulting stance phases.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from glamdring_core.base.figures import finish, subplots
from glamdring_core.robot.family import default_layout

#: One colour per motor in ``envelopes.png`` (orange is the rated curve, crimson the selected design).
MOTOR_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:cyan", "tab:olive", "tab:gray")


def plot_envelopes(path: Path | None, variants: Sequence[Mapping[str, Any]], actuators: Mapping[str, Any], margin: float,
                   selected: int | None = None, selected_points: Mapping[str, Any] | None = None,
                   catalog: Any = None) -> Any:
    """Operating points of the variants over torque–speed envelopes, per joint type.

    With ``catalog`` each variant is drawn against *its own* assigned motor (its ``actuators`` names, looked up in
    the catalogue): one envelope per motor in use, in that motor's colour, the variant's points in the same colour,
    so a point above its own motor's envelope shows as such. Without it (or for a variant with no motor assigned)
    points are drawn against ``actuators`` (the selected design's motors, or the best available), in grey.

    :param selected_points: the selected design's points after refinement (plotted as stars instead of its
        pre-refinement points)."""
    joint_types = list(actuators)  # every joint type of the robot, in its layout's order
    fig, axes = subplots(1, len(joint_types), figsize=(5 * len(joint_types), 5.6), constrained_layout=True)
    for ax, joint in zip(axes, joint_types, strict=True):
        fallback = actuators.get(joint)
        own: dict[str, Any] = {}  # motor name → actuator, in order of first use
        if fallback is not None:
            own[fallback.name] = fallback
        groups: list[tuple[Mapping[str, Any], np.ndarray, Any]] = []
        for v in variants:
            source = selected_points if (selected_points is not None and v["index"] == selected) else v["envelope_points"]
            pts = np.asarray(source.get(joint, []), dtype=float).reshape(-1, 2)
            name = (v.get("actuators") or {}).get(joint)
            act = None
            if catalog is not None and name:
                try:
                    act = own.setdefault(name, catalog.get(name))
                except Exception:  # a motor that left the catalogue: drawn against the fallback
                    act = None
            groups.append((v, pts, act))
        colour = {n: MOTOR_COLOURS[k % len(MOTOR_COLOURS)] for k, n in enumerate(own)}
        top = 1.0
        for v, pts, act in groups:
            if not len(pts):
                continue
            top = max(top, pts[:, 0].max())
            sel = v["index"] == selected
            c = "crimson" if sel else (colour[act.name] if act is not None else "0.6")
            ax.scatter(pts[:, 0], pts[:, 1], s=60 if sel else 12, marker="*" if sel else ("o" if v["feasible"] else "x"),
                       color=c, zorder=3 if sel else 2, linewidths=0.6 if sel else 1.0,
                       edgecolors="k" if sel else None)
        for k, (name, act) in enumerate(own.items()):
            w = np.linspace(0, max(getattr(act, "no_load_speed_model", top), top) * 1.05, 300)
            tau = act.max_torque(w)
            first = k == 0 and fallback is not None
            who = " (selected design)" if first and selected is not None else (" (fallback)" if first else "")
            ax.plot(w, tau, color=colour[name], lw=2.2 if first else 1.4, label=f"{name} envelope{who}")
            ax.plot(w, tau / (1 + margin), color=colour[name], ls="--", lw=1, label=None)
            if first:
                ax.plot(w, act.rated_torque_at(w), color="tab:orange", lw=1, label=f"{name} continuous (rated)")
        ax.plot([], [], color="0.3", ls="--", lw=1, label=f"envelope with {margin:.0%} margin")
        ax.set_title(joint.replace("_", "-"))
        ax.set_xlabel("|q̇| (rad/s)")
        ax.set_ylabel("max |τ| (N·m)")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.scatter([], [], color="0.3", s=12, marker="o", label="feasible variant (colour: its motor)")
        ax.scatter([], [], color="0.3", s=12, marker="x", label="infeasible variant")
        if selected is not None:
            ax.scatter([], [], color="crimson", marker="*", s=60, edgecolors="k", linewidths=0.6,
                       label="selected design (refined)")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    how = ("each variant against its own assigned motor" if catalog is not None
           else "against the selected design's motors" if selected is not None else "against the strongest motors")
    fig.suptitle(f"Operating points over actuator torque–speed envelopes ({how})")
    return finish(fig, path, dpi=110)


def plot_variants(path: Path | None, variants: Sequence[Mapping[str, Any]], v_min: float, v_max: float, p_max: float,
                  selected: int | None = None) -> Any:
    """Velocity and max per-actuator power per variant against the band and the budget."""
    idx = np.array([v["index"] for v in variants])
    vel = np.array([v["metrics"]["velocity"] for v in variants])
    powr = np.array([v["metrics"]["max_actuator_power"] for v in variants])
    feas = np.array([v["feasible"] for v in variants])
    up = np.array([v["metrics"]["upright"] for v in variants])
    colors = np.where(feas, "tab:green", np.where(up, "tab:orange", "tab:red"))
    fig, (a1, a2) = subplots(2, 1, figsize=(max(6, 0.35 * len(idx) + 3), 6.5), sharex=True, constrained_layout=True)
    a1.axhspan(v_min, v_max, color="tab:green", alpha=0.1, label=f"band [{v_min:g}, {v_max:g}] m/s")
    a1.bar(idx, vel, color=colors)
    a1.set_ylabel("mean forward velocity (m/s)")
    a2.bar(idx, powr, color=colors)
    a2.axhline(p_max, color="k", ls="--", label=f"P_max = {p_max:g} W")
    a2.set_ylabel("max actuator power (W)")
    a2.set_xlabel("variant")
    if selected is not None:
        k = int(np.flatnonzero(idx == selected)[0])
        a1.plot(selected, vel[k], "k*", ms=14, label="selected")
        a2.plot(selected, powr[k], "k*", ms=14)
    for a in (a1, a2):
        a.grid(alpha=0.3, axis="y")
    from matplotlib.patches import Patch  # deferred: matplotlib (drawing a figure)

    handles = [Patch(color="tab:green", label="feasible"), Patch(color="tab:orange", label="upright, infeasible"),
               Patch(color="tab:red", label="fell")]
    a1.legend(handles=handles + a1.get_legend_handles_labels()[0], fontsize=8, loc="upper left",
              bbox_to_anchor=(1.01, 1.0))  # beside the bars, never over them
    a2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("Variants: velocity band and power budget")
    return finish(fig, path, dpi=110)


def plot_robustness(path: Path | None, report: Mapping[str, Any], v_min: float, v_max: float, p_max: float) -> Any:
    """The randomised episodes of a design (:func:`glamdring_core.verify.robustness.randomized_evaluation`): each
    episode's velocity against its peak actuator power inside the band and the budget, and the outcome by the
    number of pushes it received."""
    runs = list(report["runs"])
    vel = np.array([r["velocity"] for r in runs])
    powr = np.array([r["max_actuator_power"] for r in runs])
    ok = np.array([r["success"] for r in runs])
    up = np.array([r["upright"] for r in runs])
    pushes = np.array([r.get("pushes", 0) for r in runs], dtype=int)
    fig, (a1, a2) = subplots(1, 2, figsize=(10.5, 4.2), constrained_layout=True,
                             gridspec_kw={"width_ratios": [1.6, 1.0]})
    a1.axvspan(v_min, v_max, color="tab:green", alpha=0.08, label=f"band [{v_min:g}, {v_max:g}] m/s")
    a1.axhline(p_max, color="k", ls="--", lw=1, label=f"P_max = {p_max:g} W")
    for mask, colour, marker, label in ((ok, "tab:green", "o", "meets the spec"),
                                        (~ok & up, "tab:orange", "s", "upright, fails a check"),
                                        (~up, "tab:red", "x", "fell")):
        if mask.any():
            a1.scatter(vel[mask], powr[mask], c=colour, marker=marker, s=28, label=f"{label} ({int(mask.sum())})")
    a1.set_xlim(0.0, max(float(vel.max(initial=0.0)) * 1.15, v_min * 1.5, 0.1))
    top = float(powr.max(initial=1.0))
    a1.set_ylim(0.0, max(1.25 * top, min(1.05 * p_max, 3.0 * top)))  # P_max shown unless far above the data
    a1.set_xlabel("mean forward velocity while upright (m/s)")
    a1.set_ylabel("peak actuator power (W)")
    a1.legend(fontsize=8, loc="best")
    a1.grid(alpha=0.3)
    counts = np.arange(pushes.max(initial=0) + 1)
    good = np.array([(ok & (pushes == c)).sum() for c in counts])
    bad = np.array([(~ok & (pushes == c)).sum() for c in counts])
    a2.bar(counts, good, color="tab:green", label="meets the spec")
    a2.bar(counts, bad, bottom=good, color="tab:red", label="fails")
    a2.set_xlabel("pushes received")
    a2.set_ylabel("episodes")
    a2.set_xticks(counts)
    from matplotlib.ticker import MaxNLocator  # deferred: matplotlib (drawing a figure)

    a2.yaxis.set_major_locator(MaxNLocator(integer=True))
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, axis="y")
    fig.suptitle(f"Randomised episodes: {ok.mean():.0%} of {len(runs)} meet the spec "
                 f"(friction, masses, motors, gains, latency, noise, pushes)")
    return finish(fig, path, dpi=110)


def plot_gait(path: Path | None, trace: Mapping[str, np.ndarray], seconds: float = 3.0, title: str = "",
              legs: Sequence[str] | None = None) -> Any:
    """Each leg's cycle, cos θ_i(t) of the controller's leg phase, and the measured foot contacts (stance); ``legs``
    names them (the robot's layout's legs; None: the default family's)."""
    legs = tuple(default_layout().legs if legs is None else legs)
    dt = float(trace["dt"])
    ox = np.cos(np.asarray(trace["leg_phases"])[:, 0, :])
    contacts = np.asarray(trace["contacts"])[int(trace.get("settle_steps", 0)):, 0, :]
    n = min(len(ox), len(contacts), int(seconds / dt))
    t = np.arange(n) * dt
    fig, (a1, a2) = subplots(2, 1, figsize=(9, 5.5), sharex=True, constrained_layout=True)
    for leg in range(len(legs)):
        a1.plot(t, ox[:n, leg], label=legs[leg])
        a2.fill_between(t, leg - 0.4, leg + 0.4, where=contacts[:n, leg], color="0.25", step="mid")
    a1.set_ylabel("cos θ_i (leg phase)")
    a1.legend(ncol=4, fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)  # above, off the curves
    a1.grid(alpha=0.3)
    a2.set_yticks(range(len(legs)), legs)
    a2.set_xlabel("time (s)")
    a2.set_ylabel("foot contact (dark)")
    fig.suptitle(title or "Gait of the selected design")
    return finish(fig, path, dpi=110)
