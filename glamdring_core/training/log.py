"""Learning diagnostics of one group training: does it learn? Written per PPO update to ``groups/gNN/training.json``.

Per PPO update, for the group and for each of its variants, over the most recent finished training episodes (a
rolling window of :data:`WINDOW_EPISODES` for the group, ``WINDOW_EPISODES // n_variants`` per variant; a 20 s
episode ends only every few updates per env, so one update alone holds too few episodes to count):

* ``fall_fraction`` — fraction of those episodes that ended in a fall (not a time-out);
* ``episode_seconds`` — their mean length (s);
* ``velocity`` — their mean forward velocity (m/s): distance over time, which is all upright time because an
  episode ends on the step it falls;
* ``power`` — their mean electrical power per actuator (W, averaged over time and the 12 actuators).

``null`` where no episode has finished yet. ``selection`` lists the checkpoint evaluations (see
:mod:`glamdring_core.training.checkpoints`) and ``selected`` the kept one.
"""

from __future__ import annotations

import json
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from glamdring_core.base.atomic_io import clean_json, write_text
from glamdring_core.base.figures import finish, subplots

WINDOW_EPISODES = 64
"""Rolling window (finished training episodes) of the group's per-update diagnostics."""
METRICS = ("fall_fraction", "episode_seconds", "velocity", "power")
TRAINING_LOG = "training.json"


LABELS = {"fall_fraction": "episodes ending in a fall", "episode_seconds": "episode length (s)",
          "velocity": "forward velocity (m/s)", "power": "power per actuator (W)"}
"""Axis labels of the training plots, one per diagnostic."""


def _mean(values) -> float | None:
    return float(np.mean(values)) if len(values) else None


def tail_mean(values: list, fraction: float = 0.2) -> float | None:
    """Mean of the non-null entries among the last ``fraction`` of ``values`` (None if there are none)."""
    return _mean([v for v in values[int(len(values) * (1 - fraction)):] if v is not None])


class TrainingLog:
    """Per-update learning diagnostics of one group (see the module docstring), JSON round-trippable."""

    def __init__(self, n_variants: int, window: int = WINDOW_EPISODES) -> None:
        self.n_variants = int(n_variants)
        self.window = int(window)
        self.recent: deque = deque(maxlen=self.window)
        per = max(4, self.window // max(self.n_variants, 1))
        self.recent_by_variant: list[deque] = [deque(maxlen=per) for _ in range(self.n_variants)]
        self.rows: dict[str, list] = {k: [] for k in ("timesteps", "wall_seconds", "episodes", *METRICS)}
        self.per_variant: list[dict[str, list]] = [{k: [] for k in METRICS} for _ in range(self.n_variants)]
        self.selection: list[dict[str, Any]] = []
        self.selected: dict[str, Any] | None = None
        self._episodes_this_update = 0

    def add_episode(self, variant: int, fell: bool, seconds: float, velocity: float, power: float) -> None:
        """Record one finished training episode of ``variant`` (index within the group)."""
        ep = (float(fell), float(seconds), float(velocity), float(power))
        self.recent.append(ep)
        if 0 <= variant < self.n_variants:
            self.recent_by_variant[variant].append(ep)
        self._episodes_this_update += 1

    @staticmethod
    def _summary(episodes) -> dict[str, float | None]:
        a = np.asarray(list(episodes), dtype=float).reshape(-1, 4)
        return {k: _mean(a[:, i]) for i, k in enumerate(METRICS)}

    def end_update(self, timesteps: int, wall_seconds: float) -> dict[str, float | None]:
        """Close one PPO update: append the group's and each variant's summary; returns the group's."""
        group = self._summary(self.recent)
        self.rows["timesteps"].append(int(timesteps))
        self.rows["wall_seconds"].append(float(wall_seconds))
        self.rows["episodes"].append(self._episodes_this_update)
        for k in METRICS:
            self.rows[k].append(group[k])
        for v, dq in enumerate(self.recent_by_variant):
            s = self._summary(dq)
            for k in METRICS:
                self.per_variant[v][k].append(s[k])
        self._episodes_this_update = 0
        return group

    def last_fraction_mean(self, key: str = "fall_fraction", fraction: float = 0.2) -> float | None:
        """Mean of ``key`` over the last ``fraction`` of updates (ignoring nulls)."""
        return tail_mean(self.rows[key], fraction)

    def to_dict(self) -> dict[str, Any]:
        return {"window_episodes": self.window, **self.rows, "per_variant": self.per_variant,
                "selection": self.selection, "selected": self.selected,
                "final_fall_fraction": self.last_fraction_mean()}

    @classmethod
    def from_dict(cls, d: dict[str, Any], n_variants: int, up_to_timesteps: int) -> TrainingLog:
        """Restore a log for a resumed training, dropping updates after ``up_to_timesteps`` (the checkpoint's)."""
        log = cls(n_variants, int(d.get("window_episodes", WINDOW_EPISODES)))
        keep = sum(1 for t in d.get("timesteps", []) if t <= up_to_timesteps)
        for k in log.rows:
            log.rows[k] = list(d.get(k, []))[:keep]
        for v in range(min(n_variants, len(d.get("per_variant", [])))):
            for k in METRICS:
                log.per_variant[v][k] = list(d["per_variant"][v].get(k, []))[:keep]
        log.selection = [s for s in d.get("selection", []) if s.get("timesteps", 0) <= up_to_timesteps]
        sel = d.get("selected")
        log.selected = sel if sel and sel.get("timesteps", 0) <= up_to_timesteps else None
        return log

    def write(self, directory: Path) -> Path:
        """Write ``training.json`` atomically, compact (it is rewritten after every update: ≈ 10 ms at 700
        updates, where indented JSON through the generic cleaner took 0.12 s)."""


        path = Path(directory) / TRAINING_LOG
        try:
            text = json.dumps(self.to_dict(), allow_nan=False, separators=(",", ":"))
        except ValueError:  # a non-finite number somewhere: the generic cleaner writes it as null

            text = json.dumps(clean_json(self.to_dict()), separators=(",", ":"))
        write_text(path, text)
        return path


#: Most per-variant curves drawn in ``training.png`` (a synthesis group has 4; a pretraining's 32 env slots are not
#: variants and are left out).
MAX_PLOTTED_VARIANTS = 8


def plot_training(path: Path | None, log: dict[str, Any], title: str = "") -> Any:
    """``training.png``: fall fraction, episode length, upright velocity and power per update, group and variants."""


    steps = np.asarray(log.get("timesteps", []), dtype=float) / 1e6
    fig, axes = subplots(1, 4, figsize=(16, 3.6), constrained_layout=True)
    per_variant = log.get("per_variant", [])
    if len(per_variant) > MAX_PLOTTED_VARIANTS:  # a pretraining's env slots change body every round: group only
        per_variant = []
    for ax, key in zip(axes, METRICS, strict=True):
        for v, pv in enumerate(per_variant):
            y = np.array([np.nan if x is None else x for x in pv.get(key, [])], dtype=float)
            if len(y) == len(steps):
                ax.plot(steps, y, lw=0.8, alpha=0.6, label=f"variant {v}")
        y = np.array([np.nan if x is None else x for x in log.get(key, [])], dtype=float)
        if len(y) == len(steps):
            ax.plot(steps, y, color="k", lw=1.8, label="group")
        for sel in log.get("selection", []):
            if sel.get("best"):
                ax.axvline(sel["timesteps"] / 1e6, color="tab:green", lw=0.6, alpha=0.5)
        if log.get("selected"):
            ax.axvline(log["selected"]["timesteps"] / 1e6, color="tab:green", lw=1.5, ls="--")
        ax.set_xlabel("PPO env-steps (millions)")
        ax.set_ylabel(LABELS[key])
        ax.grid(alpha=0.3)
        if key == "fall_fraction":
            ax.set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title + (" (green dashed: selected checkpoint)" if log.get("selected") else ""))
    return finish(fig, None if path is None else Path(path), dpi=130)


def summarise(log: dict[str, Any], fraction: float = 0.2) -> dict[str, Any]:
    """One group's training at a glance: each diagnostic averaged over the last ``fraction`` of updates, the
    number of updates and steps, and the selected checkpoint (``result.json["training"]``, ``report.md``)."""
    n = len(log.get("timesteps", []))
    sel = log.get("selected") or {}
    return {"updates": n, "timesteps": log["timesteps"][-1] if n else 0,
            "wall_seconds": log["wall_seconds"][-1] if n else 0.0,
            **{f"{k}_last20": tail_mean(log.get(k, []), fraction) for k in METRICS},
            "selected_timesteps": sel.get("timesteps"), "selected_score": sel.get("score"),
            "selected_velocity": sel.get("velocity"), "selected_upright": sel.get("upright")}


def empty_reason(logs: dict[int, dict[str, Any]]) -> str:
    """Why a learning-curve panel of ``training.png`` has no curve: no training episode finished (a curve is a
    rolling mean over finished episodes), typically a smoke budget where no env fell or reached the time-out."""
    updates = max((len(log.get("timesteps", [])) for log in logs.values()), default=0)
    steps = max((log["timesteps"][-1] for log in logs.values() if log.get("timesteps")), default=0)
    if not updates:
        return "no PPO update was logged"
    return (f"no training episode ended (by a fall\nor the time-out) in {updates} PPO update{'s' * (updates != 1)}\n"
            f"({steps:,} env-steps): the curves average\nfinished episodes; this budget is too short")


def plot_groups(path: Path | None, logs: dict[int, dict[str, Any]]) -> Any:
    """The bundle's ``training.png``: every group's learning curves (fall fraction, episode length, velocity,
    power) on shared axes, with each group's selected checkpoint marked."""

    fig, axes = subplots(1, 4, figsize=(16, 3.6), constrained_layout=True)
    for gi, (group, log) in enumerate(sorted(logs.items())):
        steps = np.asarray(log.get("timesteps", []), dtype=float) / 1e6
        color = f"C{gi % 10}"
        for ax, key in zip(axes, METRICS, strict=True):
            y = np.array([np.nan if x is None else x for x in log.get(key, [])], dtype=float)
            if len(y) == len(steps):
                ax.plot(steps, y, color=color, lw=1.4, label=f"group {group}")
            if log.get("selected"):
                ax.axvline(log["selected"]["timesteps"] / 1e6, color=color, lw=1.0, ls="--")
    for ax, key in zip(axes, METRICS, strict=True):
        ax.set_xlabel("PPO env-steps (millions)")
        ax.set_ylabel(LABELS[key])
        ax.grid(alpha=0.3)
        if not any(x is not None for log in logs.values() for x in log.get(key, [])):
            ax.text(0.5, 0.5, empty_reason(logs), transform=ax.transAxes, ha="center", va="center", fontsize=9,
                    wrap=True, color="0.3", bbox={"facecolor": "white", "edgecolor": "0.8"})
    axes[0].set_ylim(-0.02, 1.02)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, frameon=False)
    fig.suptitle("Training of each group (rolling window of finished episodes; dashed: selected checkpoint)")
    return finish(fig, None if path is None else Path(path), dpi=130)
