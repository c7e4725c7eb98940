"""``glamdring`` command line: a thin click layer over :mod:`glamdring_core.api`.

Exit codes: 0 success (feasible design), 2 bad input (the message names file, field, value and allowed range),
3 infeasible specification.
"""

from __future__ import annotations

from pathlib import Path

import click

from glamdring_core import __version__, api
from glamdring_core.cli.common import echo_json, fail, handle_errors
from glamdring_core.errors import GlamdringError
from glamdring_core.presets import PRESETS
from glamdring_core.spec import dump_toml, spec_to_toml_dict


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="glamdring")
def main() -> None:
    """glamdring: synthesize a quadruped body, its motors and a CPG gait for a task specification."""


@main.command("plugins")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def plugins_cmd(as_json: bool) -> None:
    """List installed plugins and what each registers, by kind."""
    info = api.list_plugins()
    if as_json:
        echo_json(info)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="glamdring plugins")
    for col in ("kind", "name", "plugin", "distribution"):
        table.add_column(col)
    dists = {p["name"]: p["distribution"] for p in info["plugins"]}
    for kind, entries in info["by_kind"].items():
        for e in entries:
            table.add_row(kind, e["name"], e["plugin"], dists.get(e["plugin"], ""))
    Console().print(table)


@main.command("validate")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the resolved spec as JSON.")
@handle_errors
def validate_cmd(spec_path: str, as_json: bool) -> None:
    """Check a spec file as ``run`` would before training: every field, every plugin name, the catalogue (it must
    load, with valid motors); print the resolved spec (exit 2 with a clear message when invalid)."""
    from glamdring_core.actuators import load_catalog

    spec = api.load_spec(spec_path)
    load_catalog(spec.catalog.name)
    api.resolve_run(spec, api.RunOptions())
    if as_json:
        echo_json(spec.to_dict())
    else:
        click.echo(f"{spec_path}: ok")
        click.echo(dump_toml(spec_to_toml_dict(spec)))


@main.command("run")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False))
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend plugin (mujoco|pybullet|...).")
@click.option("--objective", default=None,
              help="Design objective: any registered one (glamdring plugins; built in: speed, cot, payload); "
                   "overrides [task] objective.")
@click.option("--preset", type=click.Choice(list(PRESETS)), default=None, help="Training budget (overrides [training] preset).")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Run directory (default runs/<spec name>).")
@click.option("--seed", type=click.IntRange(0, 2**32 - 1), default=None, help="Seed (overrides [search] seed).")
@click.option("--executor", default="local", show_default=True, help="Executor plugin for group trainings (local|ray).")
@click.option("--workers", type=click.IntRange(1, 256), default=None, help="Parallel group trainings (default: CPU cores).")
@click.option("--k", "k", type=click.IntRange(1, 4096), default=None, help="Number of variants K (overrides [search] K).")
@click.option("--quiet", is_flag=True, help="No progress display.")
def run_cmd(spec_path: str, backend: str, objective: str | None, preset: str | None, out: str | None, seed: int | None,
            executor: str, workers: int | None, k: int | None, quiet: bool) -> None:
    """Synthesize a robot for SPEC: writes OUT/result.json; exit 0 feasible, 3 infeasible, 2 bad input."""
    try:
        spec = api.resolve_spec(spec_path, objective=objective, preset=preset, seed=seed, k=k)
        options = api.RunOptions(backend=backend, executor=executor, workers=workers,
                                 out=out or str(Path("runs") / Path(spec_path).stem))
        api.resolve_run(spec, options)
        click.echo(f"glamdring {__version__}: spec {spec_path} resolved (backend {backend}, objective "
                   f"{spec.task.objective}, preset {spec.training.preset}, K={spec.k}, out {options.out})", err=True)
        outcome = api.run_synthesis(spec, options, progress=not quiet)
    except GlamdringError as exc:
        fail(exc)
    click.echo(outcome.summary)
    raise SystemExit(0 if outcome.feasible else 3)


def _add_subcommands() -> None:
    """Attach the command groups that live in their own modules (one module per area)."""
    import importlib

    for module, names in _SUBCOMMANDS:
        mod = importlib.import_module(f"glamdring_core.cli.{module}")
        for name in names:
            main.add_command(getattr(mod, name))


_SUBCOMMANDS: list[tuple[str, tuple[str, ...]]] = [
    ("catalog", ("catalog",)),
    ("design", ("bounds", "sample")),
    ("model", ("model", "crosscheck_cmd")),
    ("cpg", ("cpg",)),
    ("gait", ("gait",)),
    ("synthesis", ("train", "evaluate", "report", "render")),
    ("experiment", ("experiment",)),
]

_add_subcommands()
