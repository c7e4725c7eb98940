"""``glamdring cpg …``: inspect the Hopf CPG alone (no robot, no physics)."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from glamdring_core.base.atomic_io import clean_json
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.figures import check_plot_path, finish, subplots
from glamdring_core.base.layout import joint_type_label
from glamdring_core.cli.common import fail
from glamdring_core.cli.options import bounded
from glamdring_core.env.controller import OpenLoopTrace
from glamdring_core.env.gaits import GAIT_NAMES, classify
from glamdring_core.extend import registry as plugins
from glamdring_core.robot.family import default_layout


def _round(a, nd: int = 6):
    return (np.round(np.asarray(a, dtype=float), nd) + 0.0).tolist()


def trace_payload(trace, every: int) -> dict:
    """JSON-ready form of a :class:`glamdring_controller_hopf.CPGTrace`, decimated to every ``every``-th sample."""
    sl = slice(None, None, every)
    phases = trace.measured_phases()
    return {
        "t": _round(trace.t[sl], 4),
        "x": _round(trace.x[sl]),
        "y": _round(trace.y[sl]),
        "targets": _round(trace.targets[sl]),
        "omega": trace.omega,
        "mu": trace.mu,
        "gait": trace.gait,
        "dt": trace.dt,
        "every": every,
        "s": _round(trace.s),
        "b": _round(trace.b),
        "measured_frequency": trace.measured_frequency(),
        "measured_radius": trace.measured_radius(),
        "phases": _round(phases),
        "nearest_gait": classify(phases).gait,
    }


def plot_trace(trace, path: str) -> None:
    """Write a PNG of the oscillator states and the joint targets of one trace."""

    layout = default_layout()  # the CPG alone drives no robot: the default family's joints, leg-major
    legs, nj = layout.legs, layout.joints_per_leg
    # distinct widths/dashes so legs that move together (e.g. FL and RR in a trot) stay visible
    styles = (("-", 3.0), ("-", 3.0), ("--", 1.4), (":", 1.8))
    fig, axes = subplots(1 + nj, 1, figsize=(9, 10), sharex=True)
    first, *rest = layout.leg_joints  # y drives a leg's first joint, x the others
    titles = (f"oscillator state x (drives {' and '.join(joint_type_label(j) for j in rest)})",
              f"{joint_type_label(first, '-')} target (rad), from y",
              *(f"{joint_type_label(j, '-')} target (rad)" for j in rest))
    for i, leg in enumerate(legs):
        ls, lw = styles[i % len(styles)]
        axes[0].plot(trace.t, trace.x[:, i], ls=ls, lw=lw, label=leg)
        for j in range(nj):
            axes[j + 1].plot(trace.t, trace.targets[:, nj * i + j], ls=ls, lw=lw, label=leg)
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=len(legs), fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"Hopf CPG, {trace.gait}: ω = {trace.omega:g} rad/s, μ = {trace.mu:g} "
                 f"(measured {trace.measured_frequency():.3f} rad/s, r = {trace.measured_radius():.3f}); "
                 f"s = {np.round(trace.s, 3).tolist()} rad/unit",
                 fontsize=10)
    fig.tight_layout()
    finish(fig, Path(path), dpi=110)


@click.group("cpg")
def cpg() -> None:
    """Inspect the Hopf CPG controller on its own."""


@cpg.command("trace")
@click.option("--omega", type=bounded("cpg trace --omega"), default=5.0, show_default=True, help="angular frequency ω (rad/s), [1, 15]")
@click.option("--mu", type=bounded("cpg trace --mu"), default=1.0, show_default=True, help="squared amplitude μ, [0.1, 4]")
@click.option("--gait", type=str, default="trot", show_default=True, help=f"phase pattern: {', '.join(GAIT_NAMES)}")
@click.option("--seconds", type=bounded("cpg trace --seconds"), default=5.0, show_default=True, help="duration (s)")
@click.option("--upper", "l_upper", type=bounded("cpg trace --upper"), default=0.3, show_default=True,
              help="upper link l_upper (m) for the stance pose")
@click.option("--l-upper", "l_upper_alias", type=bounded("cpg trace --upper"), default=None, hidden=True,
              help="Old name of --upper.")
@click.option("--lower", "l_lower", type=bounded("cpg trace --lower"), default=0.3, show_default=True,
              help="lower link l_lower (m) for the stance pose")
@click.option("--l-lower", "l_lower_alias", type=bounded("cpg trace --lower"), default=None, hidden=True,
              help="Old name of --lower.")
@click.option("--every", type=bounded("cpg trace --every"), default=1, show_default=True, help="keep every N-th sample in the output")
@click.option("--seed", type=bounded("cpg trace --seed"), default=None, help="perturb the initial state with this seed (default: none)")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--plot", "plot", type=click.Path(dir_okay=False, writable=True), default=None,
              help="write a PNG of the trace")
def trace_cmd(omega, mu, gait, seconds, l_upper, l_upper_alias, l_lower, l_lower_alias, every, seed, as_json,
              plot) -> None:
    """Oscillator states and joint targets of the CPG alone, at fixed ω, μ and a canonical gait."""
    l_upper = l_upper if l_upper_alias is None else l_upper_alias
    l_lower = l_lower if l_lower_alias is None else l_lower_alias

    try:
        family = plugins.registry("controller").get("hopf")
        if not isinstance(family, OpenLoopTrace):
            raise GlamdringError("the registered controller 'hopf' has no open-loop trace (default_stance, "
                                 "open_loop_targets)")
        if plot:

            check_plot_path(plot)
        rng = None if seed is None else np.random.default_rng(seed)
        trace = family.open_loop_targets(seconds, omega, mu, gait, stance=family.default_stance(l_upper, l_lower),
                                         rng=rng)
        payload = trace_payload(trace, every)
        if plot:
            try:
                plot_trace(trace, plot)
            except OSError as exc:
                raise GlamdringError(f"cannot write plot {plot!r}: {exc}") from exc
    except GlamdringError as exc:
        fail(exc)
        return
    if as_json:

        # compact (traces are long); NaN (e.g. a frequency not measurable in a short trace) is written as null
        click.echo(json.dumps(clean_json(payload), separators=(",", ":"), allow_nan=False))
        return
    click.echo(f"Hopf CPG {gait}: ω = {omega:g} rad/s, μ = {mu:g}, {seconds:g} s at dt = {trace.dt:g} s")
    click.echo(f"measured frequency {payload['measured_frequency']:.4f} rad/s, radius {payload['measured_radius']:.4f}"
               f", φ_0j = {[round(p, 3) for p in payload['phases']]} rad → {payload['nearest_gait']}")
    head = "t(s)   " + " ".join(f"x_{leg:<5}" for leg in ("FL", "FR", "RL", "RR")) + "  " + \
        " ".join(f"{leg}_{j:<4}" for leg in ("FL", "FR", "RL", "RR") for j in ("hr", "hp", "k"))
    click.echo(head)
    step = every if every > 1 else 10
    for i in range(0, len(trace.t), step):
        row = f"{trace.t[i]:6.2f} " + " ".join(f"{v:7.3f}" for v in trace.x[i]) + "  " + \
            " ".join(f"{v:7.3f}" for v in trace.targets[i])
        click.echo(row)
    if plot:
        click.echo(f"wrote {plot}")
