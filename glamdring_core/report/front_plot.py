"""``pareto.png``: the design search's trade-offs — CoT against velocity and against motor cost, every screened body ×
motor set that meets the spec, the Pareto front over (CoT ↓, velocity ↑, cost ↓) marked, the finalists and the chosen
design highlighted."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from glamdring_core.base.figures import finish, subplots

CUT = 2.5
"""The CoT axis ends at this multiple of the best CoT: the far, costly tail would squash the front."""


def plot_pareto(path: Path | None, front: Sequence[dict[str, Any]], result: Any) -> Any:
    """Write the two-panel trade-off figure for ``front`` (``front.json`` rows) and ``result`` (its finalists)."""

    fig, (ax_v, ax_c) = subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    rows = [r for r in front if r["cot"] is not None]
    if rows:
        v = np.array([r["velocity"] for r in rows])
        cot = np.array([r["cot"] for r in rows])
        cost = np.array([r["cost_usd"] for r in rows])
        on = np.array([r.get("pareto", False) for r in rows])
        sc = ax_v.scatter(v, cot, c=cost, s=6, cmap="viridis", alpha=0.5, linewidths=0, label="body × motor set")
        fig.colorbar(sc, ax=ax_v, label="motor cost (USD, 12 motors)")
        sc2 = ax_c.scatter(cost, cot, c=v, s=6, cmap="plasma", alpha=0.5, linewidths=0, label="body × motor set")
        fig.colorbar(sc2, ax=ax_c, label="velocity (m/s)")
        for ax, x in ((ax_v, v), (ax_c, cost)):
            ax.scatter(x[on], cot[on], s=22, facecolors="none", edgecolors="k", linewidths=0.8,
                       label="Pareto front (CoT, v, cost)")
    fin = [f for f in (result.finalists or []) if f.get("cot") is not None]
    chosen = None if result.design is None else result.design.variant
    for f in fin:
        star = f["variant"] == chosen
        kw = {"marker": "*" if star else "D", "s": 220 if star else 60, "edgecolors": "k", "zorder": 5,
              "c": "gold" if star else ("tab:red" if f["feasible"] else "lightgray")}
        label = "chosen design (as built)" if star else "finalist (as built)"
        ax_v.scatter([f["velocity"]], [f["cot"]], label=label, **kw)
        ax_c.scatter([f["cost_usd"]], [f["cot"]], label=label, **kw)
    top = None
    if rows:
        best = float(np.min([r["cot"] for r in rows]))
        top = max(CUT * best, max((f["cot"] for f in fin), default=best) * 1.05)
    ax_v.set_xlabel("mean forward velocity v̄ (m/s)")
    ax_c.set_xlabel("motor cost (USD, 12 motors)")
    for ax in (ax_v, ax_c):
        ax.set_ylabel("cost of transport, electrical" + (f" (axis cut at {CUT:g}× the best)" if top else ""))
        if top:
            ax.set_ylim(top=top)
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        seen = dict(zip(labels, handles, strict=True))
        ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                  frameon=False)  # below the axes: never over the front
    screen = result.screen or {}
    fig.suptitle(f"Design search: {len(rows)} body × motor sets meeting the spec over {screen.get('n', '?')} screened "
                 "bodies (screen: zero-shot estimates; finalists: as built after Refine)", fontsize=10)
    return finish(fig, path, dpi=150)
