"""``glamdring pretrain`` (the morphology-conditioned prior) and ``glamdring map`` (the design-space map)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from glamdring_core import api
from glamdring_core.cli.common import echo_json, handle_errors, nonempty_path, spec_file
from glamdring_core.cli.options import bounded
from glamdring_core.extend import registry as plugins


@click.command("pretrain")
@click.option("--out", required=True, type=click.Path(file_okay=False), callback=nonempty_path,
              help="Output directory (policy files, prior.json, training diagnostics); a rerun resumes.")
@click.option("--steps", type=bounded("pretrain --steps"), default=6_000_000, show_default=True,
              help="PPO env-steps over the whole design box.")
@click.option("--seed", type=bounded("pretrain --seed"), default=0, show_default=True, help="Seed of the bodies, payloads and PPO.")
@click.option("--workers", type=bounded("pretrain --workers"), default=None,
              help="Processes for the coverage map drawn after training (default: CPU cores); the training itself is "
                   "one PPO process.")
@click.option("--coverage-grid", type=bounded("pretrain --coverage-grid"), default=8, show_default=True,
              help="Grid side of the coverage map (DIR/coverage: the prior zero-shot over the default spec's box); 0 "
                   "skips it.")
@click.option("--quiet", is_flag=True, help="No progress display.")
@click.option("--json", "as_json", is_flag=True, help="Print prior.json.")
@handle_errors
def pretrain(out: str, steps: int, seed: int, workers: int | None, coverage_grid: int, quiet: bool,
             as_json: bool) -> None:
    """Train one morphology-conditioned CPG policy over the whole admissible link box (a new body set every few
    updates, payload 0–50 % of the nominal mass): a prior that synthesis fine-tunes from (``--init``). Then map it
    zero-shot over the box (DIR/coverage/map.json, map.png) to show where it already walks."""

    from glamdring_core.pipeline.design_map import map_design_space  # deferred: torch (the training stack)
    from glamdring_core.training.prior import pretrain as run_pretrain  # deferred: torch (the training stack)
    from glamdring_core.training.prior import prior_spec  # deferred: torch (the training stack)

    record = run_pretrain(out, steps, seed, progress=not quiet, command=shlex.join(["glamdring", *sys.argv[1:]]))
    if coverage_grid and not (Path(out) / "coverage" / "map.json").exists():
        cov = map_design_space(prior_spec(), Path(out) / "coverage", grid=coverage_grid, policy=out, workers=workers)
        record = {**record, "coverage": {k: cov[k] for k in ("feasible_cells", "admissible_cells", "map", "plot")}}
    if as_json:
        echo_json(record)
    else:
        click.echo(f"prior in {out}: {record['steps']:,} steps in {record['wall_seconds'] / 60:.1f} min; "
                   f"late-training fall fraction {record.get('final_fall_fraction')}")


@click.command("map")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--grid", type=bounded("map --grid"), default=12, show_default=True, help="Grid side N (N×N cells).")
@click.option("--policy", default="prior", show_default=True,
              help="prior (the shipped prior), a glamdring pretrain output, or a run directory (its policy, and "
                   "its variants and design overlaid).")
@click.option("--out", required=True, type=click.Path(file_okay=False), callback=nonempty_path,
              help="Output directory: map.json, map_info.json, map.png.")
@click.option("--workers", type=bounded("map --workers"), default=None, help="Parallel evaluation processes.")
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend plugin (mujoco|pybullet|...).")
@click.option("--json", "as_json", is_flag=True, help="Print the map as JSON.")
@handle_errors
def map_cmd(spec_path: str, grid: int, policy: str, out: str, workers: int | None, backend: str,
            as_json: bool) -> None:
    """Zero-shot evaluation of a policy over an N×N grid of (l_upper, l_lower) in SPEC's admissible box: where the
    task can be met, and which check fails elsewhere."""
    from glamdring_core.pipeline.design_map import map_design_space  # deferred: torch (the training stack)

    spec = api.load_spec(spec_path)
    plugins.registry("simulator").get(backend)
    res = map_design_space(spec, out, grid=grid, policy=policy, workers=workers, backend=backend)
    if as_json:
        echo_json(res)
    else:
        click.echo(f"map of {spec_path} under {res['policy']}: {res['feasible_cells']}/{res['admissible_cells']} "
                   f"admissible cells feasible ({res['wall_seconds']:.0f} s) → {res['map']}, {res['plot']}")
