"""``glamdring experiment NAME``: reproduce the paper's ablation, payload-robustness and emergent-gait experiments."""

from __future__ import annotations

from pathlib import Path

import click

from glamdring_core.cli.common import echo_json, handle_errors, nonempty_path
from glamdring_core.cli.options import bounded
from glamdring_core.spec.presets import PRESETS


@click.command("experiment")
@click.argument("name", type=click.Choice(["ablation", "payload", "gaits"]))
@click.option("--preset", type=click.Choice(list(PRESETS)), default="quick", show_default=True,
              help="Training budget of every sub-run.")
@click.option("--seeds", type=bounded("experiment --seeds"), default=None,
              help="Seeds 0…N−1 per setting (default 3; the payload test with --k: 1, the paper's one run of K; the "
                   "gait test's settings fix their own seeds).")
@click.option("--k", "k", type=bounded("experiment --k"), default=None,
              help="payload only: variants per training payload, the K of each sub-run (paper: 32; default the "
                   "preset's K).")
@click.option("--out", type=click.Path(file_okay=False), default=None, callback=nonempty_path,
              help="Output directory (default runs/<NAME>).")
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend (mujoco|pybullet|...).")
@click.option("--executor", default="local", show_default=True, help="Executor plugin for trainings (local|ray).")
@click.option("--workers", type=bounded("experiment --workers"), default=None, help="Parallel trainings (default: CPU cores).")
@click.option("--include", multiple=True, type=click.Path(file_okay=False),
              help="gaits only: more run directories to collect designs from (repeatable).")
@click.option("--spec", "specs", multiple=True,
              help="ablation only: run these of its specs (default, payload50, power40w; repeatable; default all).")
@click.option("--quiet", is_flag=True, help="No progress display.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (files and summary).")
@handle_errors
def experiment(name: str, preset: str, seeds: int | None, k: int | None, out: str | None, backend: str, executor: str, workers: int | None,
               include: tuple[str, ...], specs: tuple[str, ...], quiet: bool, as_json: bool) -> None:
    """Run experiment NAME (ablation | payload | gaits) into OUT: table.md, NAME.csv, NAME.json, NAME.png.

    A rerun with the same OUT reuses every finished sub-run.
    """
    from glamdring_core.experiments import ExperimentOptions, run_experiment  # deferred: torch (the training stack)

    log = None if quiet or as_json else (lambda msg: click.echo(msg, err=True))
    if seeds is None:
        seeds = 1 if name == "payload" and k is not None else 3
    opts = ExperimentOptions(out=Path(out or Path("runs") / name), preset=preset, seeds=seeds, k=k, backend=backend,
                             executor=executor, workers=workers, progress=not (quiet or as_json), log=log)
    result = run_experiment(name, opts, include=[Path(p) for p in include], specs=specs)
    if as_json:
        echo_json(result.to_dict())
        return
    click.echo(result.summary)
    for kind, path in result.files.items():
        click.echo(f"  {kind}: {path}")
