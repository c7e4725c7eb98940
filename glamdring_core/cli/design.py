"""``glamdring bounds`` and ``glamdring sample``: the design space of a spec (Algorithm 1 lines 2–4).

``bounds SPEC --json`` prints ``{"upper": [lo, hi], "lower": [lo, hi]}`` (m). ``sample SPEC [--k N] [--seed N]
--json`` prints the K sampled variants, each with link lengths (m), nominal PD gains and stance pose.
"""

from __future__ import annotations

from typing import Any

import click

from glamdring_core import api
from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.layout import joint_type_abbrev
from glamdring_core.cli.common import echo_json, handle_errors, spec_file
from glamdring_core.cli.options import bounded
from glamdring_core.robot.design import LinkBounds
from glamdring_core.robot.family import family_for
from glamdring_core.spec.loader import load_spec


def spec_bounds(spec: Any) -> tuple[LinkBounds, Any]:
    """The admissible box 𝓛 of a spec and the catalogue it was computed from."""

    catalog = load_catalog(spec.catalog.name)
    family = family_for(spec.robot, spec.source)
    return family.link_bounds(spec.body.to_body(), catalog, spec.task.payload_mass), catalog


def spec_variants(spec: Any, k: int | None = None, seed: int | None = None) -> list[dict[str, Any]]:
    """The spec's K variants (:func:`glamdring_core.api.sample`) as plain data: index, link lengths, PD gains,
    stance pose.

    PD gains use the catalogue's strongest unit on every joint (the nominal actuators before assignment, as the
    bounds assume); Refine re-tunes them with the chosen motors.
    """

    return [{"index": v.index, "link_lengths": {"upper": v.l_upper, "lower": v.l_lower},
             "pd": {"kp": dict(v.kp), "kd": dict(v.kd)}, "stance": dict(v.stance)} for v in api.sample(spec, k, seed)]


@click.command("bounds")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def bounds(spec_path: str, as_json: bool) -> None:
    """Print the admissible link-length box of SPEC (m)."""

    box, catalog = spec_bounds(load_spec(spec_path))
    if as_json:
        echo_json(box.to_dict())
        return
    click.echo(f"upper link: [{box.upper[0]:.3f}, {box.upper[1]:.3f}] m")
    click.echo(f"lower link: [{box.lower[0]:.3f}, {box.lower[1]:.3f}] m")
    click.echo(f"(strongest actuator: {catalog.strongest().name})")


@click.command("sample")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--k", "k", type=bounded("sample --k"), default=None, help="Number of variants (default: the spec's K).")
@click.option("--seed", type=bounded("sample --seed"), default=None, help="Sampler seed (default: the spec's).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON array.")
@handle_errors
def sample(spec_path: str, k: int | None, seed: int | None, as_json: bool) -> None:
    """Sample SPEC's link-length variants with their PD gains and stance pose."""

    variants = spec_variants(load_spec(spec_path), k, seed)
    if as_json:
        echo_json(variants)
        return
    joint_types = list(variants[0]["pd"]["kp"]) if variants else []  # the robot's joint types, in its order
    gains = [(f"{g}_{joint_type_abbrev(j)}", g, j) for g in ("kp", "kd") for j in joint_types]
    click.echo(f"{'#':>3} {'l_upper':>8} {'l_lower':>8} " + " ".join(f"{h:>7}" for h, _, _ in gains) + " "
               + " ".join(f"{j:>{max(7, len(j))}}" for j in joint_types) + f" {'h':>6}")
    for v in variants:
        ll, pd, st = v["link_lengths"], v["pd"], v["stance"]
        click.echo(f"{v['index']:>3} {ll['upper']:>8.3f} {ll['lower']:>8.3f} "
                   + " ".join(f"{pd[g][j]:>7.1f}" if g == "kp" else f"{pd[g][j]:>7.2f}" for _, g, j in gains) + " "
                   + " ".join(f"{st[j]:>{max(7, len(j))}.3f}" for j in joint_types) + f" {st['height']:>6.3f}")
