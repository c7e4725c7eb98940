"""``glamdring map``: a policy evaluated zero-shot over an N×N grid of the admissible link box.

Each grid point (l_upper, l_lower) that the admissibility rules accept becomes a robot exactly as synthesis builds a
variant (nominal motors, the spec's payload, TunePD gains and stance) and is rolled out deterministically under the
policy — the shipped prior, a pretrain output, or a run's bundle policy — for the preset's evaluation time. Every
cell is then checked like a sampled variant: velocity band, upright, per-actuator power budget and torque–speed
coverage by the catalogue (the cheapest covering motors). The result is the design-space picture: where in the box
the task can be met, and which check fails elsewhere.

Writes ``map.json`` (a list of cells: ``upper``, ``lower`` (m), ``admissible``, ``velocity`` (m/s),
``max_actuator_power`` (W), ``upright``, ``feasible``, ``cot``, ``cot_mechanical``, ``reasons``, ``actuators``,
``gait`` (nearest canonical gait), ``frequency`` (mean CPG frequency, Hz)), ``map_info.json`` (policy,
grid, box, overlay) and ``map.png`` (four heat maps, with a run's sampled variants and selected design overlaid).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.base.atomic_io import check_out_path, write_json
from glamdring_core.base.errors import BundleError, GlamdringError
from glamdring_core.base.figures import finish, subplots
from glamdring_core.bundle.load import load_result, observation_bounds
from glamdring_core.bundle.policy_meta import read_policy_meta
from glamdring_core.env.gaits import classify
from glamdring_core.judge.feasibility import check_variant
from glamdring_core.pipeline.context import Context, robot_for, tuned_variant
from glamdring_core.pipeline.screen import evaluate_robots
from glamdring_core.robot.design import EmptyDesignSpaceError, Morphology, nominal_actuators
from glamdring_core.training.prior import PRIOR_FILE, load_prior, shipped_prior_dir

MAP_FILE = "map.json"
MAP_INFO = "map_info.json"
MAP_PLOT = "map.png"
#: Default grid side N (N × N cells).
DEFAULT_GRID = 12


@attrs.frozen
class MapPolicy:
    """Where the evaluated policy comes from: its directory (``policy.safetensors``/``policy.json``), the link box
    its observation is normalised over, and an optional run to overlay."""

    label: str
    directory: Path
    observation_bounds: tuple[tuple[float, float], tuple[float, float]]
    action_mode: str
    run: Any = None
    """The :class:`~glamdring_core.bundle.record.RunResult` to overlay (``--policy RUN_DIR``), else None."""


def map_policy(source: str) -> MapPolicy:
    """``prior`` (the shipped prior), a pretrain output directory, or a run directory with a policy."""

    if source == "prior" or (Path(source) / PRIOR_FILE).exists():
        directory = shipped_prior_dir() if source == "prior" else Path(source)
        if not (directory / PRIOR_FILE).exists():
            raise GlamdringError("--policy prior: no prior is shipped with this installation")
        prior = load_prior(directory)
        return MapPolicy(f"prior ({directory})", directory, prior.observation_bounds, prior.ranges.action_mode)

    d = Path(source)
    result = load_result(d)
    if not (d / "policy.safetensors").exists():
        raise BundleError(f"{d}: no policy.safetensors (an infeasible run has no policy to map; use --policy prior)")
    meta = read_policy_meta(d)
    obs = observation_bounds(result, meta, d)
    return MapPolicy(f"run {d}", d, obs, str(meta.get("action_mode", "increment")), result)


def grid_points(bounds: Any, n: int) -> list[tuple[float, float]]:
    """The N×N (l_upper, l_lower) grid over the box (m), edges included, l_upper varying slowest."""
    us = np.linspace(bounds.upper[0], bounds.upper[1], n)
    ls = np.linspace(bounds.lower[0], bounds.lower[1], n)
    return [(float(u), float(ll)) for u in us for ll in ls]


def map_design_space(spec: Any, out: str | Path, grid: int = DEFAULT_GRID, policy: str = "prior",
                     workers: int | None = None, backend: str = "mujoco") -> dict[str, Any]:
    """Evaluate ``policy`` over the spec's link box (see the module docstring); returns the ``--json`` document."""

    if isinstance(grid, bool) or not isinstance(grid, int) or not 2 <= grid <= 64:
        raise GlamdringError(f"--grid {grid}: allowed an integer in [2, 64]")
    t0 = time.time()
    source = map_policy(policy)
    out = check_out_path(out)
    ctx = Context.create(spec, out, backend)

    try:
        bounds = ctx.family.link_bounds(ctx.body, ctx.catalog, ctx.payload)
    except EmptyDesignSpaceError as exc:
        raise GlamdringError(f"{spec.source}: nothing to map: {exc}") from None
    points = grid_points(bounds, grid)
    ok = ctx.family.admissible(np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    acts = nominal_actuators(ctx.family.joint_types, spec.catalog.name)
    robots = []
    for i, (u, ll) in enumerate(points):
        if ok[i]:
            robots.append(robot_for(ctx, tuned_variant(ctx, i, Morphology(u, ll), 0, acts, ctx.payload)))
    cfg = spec.training_config
    options = {"eval_seconds": cfg.eval_seconds, "settle_seconds": cfg.settle_seconds, "backend": backend,
               "bounds": source.observation_bounds, "seed": 0, "physics_dt": cfg.physics_dt,
               "control_dt": cfg.control_dt, "action_mode": source.action_mode,
               "controller": spec.controller.name}

    metrics = evaluate_robots(robots, source.directory, ctx.band, options, workers)
    t = spec.task
    cells, k = [], 0
    for i, (u, ll) in enumerate(points):
        cell: dict[str, Any] = {"upper": u, "lower": ll, "admissible": bool(ok[i])}
        if not ok[i]:
            cell.update(velocity=None, max_actuator_power=None, upright=False, feasible=False, cot=None,
                        cot_mechanical=None, reasons=["inadmissible geometry (aspect ratio or no stance pose)"],
                        actuators=None, gait=None, frequency=None)
        else:
            m = metrics[k]
            k += 1
            f = check_variant(m, t.v_min, t.v_max, t.p_max, ctx.catalog, ctx.margin)
            cell.update(velocity=m.velocity, max_actuator_power=m.max_actuator_power, upright=m.upright,
                        feasible=f.feasible, cot=m.cot, cot_mechanical=m.cot_mechanical,
                        reasons=[r.message for r in f.reasons],
                        actuators={j: f.assignment.actuators[j] for j in ctx.family.joint_types},
                        gait=classify(m.phases).gait, frequency=_mean_frequency(m.cpg))
        cells.append(cell)
    overlay = None
    if source.run is not None:
        r = source.run
        overlay = {"variants": [[v["link_lengths"]["upper"], v["link_lengths"]["lower"]] for v in r.variants],
                   "selected": None if r.design is None else [r.design.link_lengths["upper"],
                                                             r.design.link_lengths["lower"]]}
    info = {"policy": source.label, "grid": grid, "bounds": bounds.to_dict(), "backend": backend,
            "band": {"v_min": t.v_min, "v_max": t.v_max, "p_max": t.p_max}, "payload_mass": ctx.payload,
            "feasible_cells": sum(c["feasible"] for c in cells), "admissible_cells": int(ok.sum()),
            "overlay": overlay, "wall_seconds": time.time() - t0}
    write_json(out / MAP_FILE, cells)
    write_json(out / MAP_INFO, info)
    plot_map(out / MAP_PLOT, cells, grid, info)
    return {**info, "map": str(out / MAP_FILE), "plot": str(out / MAP_PLOT), "cells": cells}


def _mean_frequency(cpg: dict[str, Any]) -> float | None:
    """Mean CPG frequency ω/2π (Hz) over the legs, from the time-averaged controller parameters."""
    omega = cpg.get("omega")
    if omega is None:
        return None
    return float(np.mean(np.asarray(omega, dtype=float)) / (2 * np.pi))


def plot_map(path: Path | None, cells: list[dict[str, Any]], grid: int, info: dict[str, Any]) -> Any:
    """``map.png``: velocity, max actuator power, upright and feasible over the box, with the overlay."""
    from matplotlib.colors import ListedColormap  # deferred: matplotlib (drawing a figure)


    up = np.array([c["upper"] for c in cells]).reshape(grid, grid)
    lo = np.array([c["lower"] for c in cells]).reshape(grid, grid)

    def field(key: str) -> np.ndarray:
        return np.array([np.nan if c[key] is None else float(c[key]) for c in cells]).reshape(grid, grid)

    adm = np.array([c["admissible"] for c in cells]).reshape(grid, grid)
    band, p_max = info["band"], info["band"]["p_max"]
    fig, axes = subplots(2, 2, figsize=(10, 8.4), constrained_layout=True)
    extent = (lo.min(), lo.max(), up.min(), up.max())
    panels = [
        ("velocity", "mean forward velocity (m/s)", "viridis", field("velocity"), None),
        ("max_actuator_power", f"max per-actuator power (W); P_max = {p_max:g}", "magma", field("max_actuator_power"),
         None),
        ("upright", "upright through the evaluation", ListedColormap(["tab:red", "tab:green"]),
         np.where(adm, field("upright"), np.nan), (0, 1)),
        ("feasible", f"feasible (band [{band['v_min']:g}, {band['v_max']:g}] m/s, P_max, envelope)",
         ListedColormap(["lightgray", "tab:green"]), np.where(adm, field("feasible"), np.nan), (0, 1)),
    ]
    for ax, (_key, title, cmap, z, lim) in zip(axes.flat, panels, strict=True):
        im = ax.imshow(z, origin="lower", extent=extent, aspect="auto", cmap=cmap, interpolation="nearest",
                       vmin=None if lim is None else lim[0], vmax=None if lim is None else lim[1])
        if lim is None:
            fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("lower leg l_lower (m)")
        ax.set_ylabel("upper leg l_upper (m)")
        ov = info.get("overlay")
        if ov:
            pts = np.array(ov["variants"])
            if len(pts):
                ax.plot(pts[:, 1], pts[:, 0], "o", mfc="none", mec="white", ms=6, label="sampled variants")
            if ov.get("selected"):
                ax.plot(ov["selected"][1], ov["selected"][0], "*", color="gold", mec="k", ms=15, label="selected")
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Design-space map: {info['policy']} zero-shot, {info['feasible_cells']}/{info['admissible_cells']} "
                 "admissible cells feasible (grey/no colour: inadmissible)", fontsize=10)
    return finish(fig, path, dpi=150)
