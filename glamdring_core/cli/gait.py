"""``glamdring gait …``: classify inter-leg phase patterns against the canonical gaits."""

from __future__ import annotations

import click

from glamdring_core.base.errors import FieldError, GlamdringError
from glamdring_core.cli.common import echo_json, fail
from glamdring_core.env.gaits import CANONICAL_GAITS, classify


def parse_phases(text: str) -> list[float]:
    """Comma-separated phases in rad → list of floats (FieldError naming the bad entry)."""
    parts = [p.strip() for p in text.split(",")]
    out = []
    for i, p in enumerate(parts):
        try:
            out.append(float(p))
        except ValueError:
            raise FieldError("<cli>", f"--phases[{i}]", p, "a number in rad (e.g. \"0,-3.14,-3.14,0.03\")",
                             "not a number") from None
    return out


@click.group("gait")
def gait() -> None:
    """Inter-leg phase patterns and the canonical gaits."""


@gait.command("classify")
@click.option("--phases", required=True,
              help="leading row φ_0j of the phase matrix in rad, e.g. \"0,-3.14,-3.14,0.03\" (or φ_01,φ_02,φ_03)")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
def classify_cmd(phases: str, as_json: bool) -> None:
    """Nearest canonical gait (walk, trot, pace, bound) of a phase row, by circular Euclidean distance."""
    try:
        match = classify(parse_phases(phases))
    except GlamdringError as exc:
        fail(exc)
        return
    if as_json:
        echo_json(match.to_dict())
        return
    rel = ", ".join(f"{p:.4f}" for p in match.relative_phases)
    click.echo(f"nearest gait: {match.gait} (distance {match.distance:.4f} cycles)")
    click.echo(f"relative phases p_j = φ_0j/2π mod 1: [{rel}]")
    for name, d in sorted(match.all_distances.items(), key=lambda kv: kv[1]):
        click.echo(f"  {name:<6} {list(CANONICAL_GAITS[name])}  distance {d:.4f}")
