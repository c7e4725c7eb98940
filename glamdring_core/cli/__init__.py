"""``glamdring`` command line: a thin click layer over :mod:`glamdring_core.api`.

Exit codes: 0 success (feasible design), 2 bad input (the message names file, field, value and allowed range),
3 infeasible specification.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from glamdring_core import __version__, api
from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.atomic_io import write_text
from glamdring_core.base.errors import GlamdringError, SpecError
from glamdring_core.cli.common import (
    GlamdringGroup,
    bundled_spec_names,
    debugging,
    echo_json,
    fail,
    handle_errors,
    nonempty_path,
    one_line,
    spec_file,
    spec_files,
)
from glamdring_core.spec.loader import bundled_spec, dropped_budget_overrides
from glamdring_core.spec.presets import PRESETS
from glamdring_core.spec.resolved import dump_toml, spec_to_toml_dict


@click.group(cls=GlamdringGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="glamdring")
@click.option("--debug", is_flag=True, help="Show the traceback of an unexpected error (also GLAMDRING_DEBUG=1).")
@click.pass_context
def main(ctx: click.Context, debug: bool) -> None:
    """glamdring: synthesize a quadruped body, its motors and a CPG gait for a task specification."""
    ctx.obj = {"debug": debug}


@main.command("plugins")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def plugins_cmd(as_json: bool) -> None:
    """List installed plugins and what each registers, by kind."""
    info = api.list_plugins()
    if as_json:
        echo_json(info)
        return

    table = Table(title="glamdring plugins")
    for col in ("kind", "name", "plugin", "distribution"):
        table.add_column(col)
    dists = {p["name"]: p["distribution"] for p in info["plugins"]}
    for kind, entries in info["by_kind"].items():
        for e in entries:
            table.add_row(kind, e["name"], e["plugin"], dists.get(e["plugin"], ""))
    Console().print(table)


@main.command("validate")
@click.argument("spec_paths", metavar="SPEC...", nargs=-1, required=True, type=click.Path(), callback=spec_files)
@click.option("--json", "as_json", is_flag=True, help="Print the resolved spec(s) as JSON.")
def validate_cmd(spec_paths: tuple[str, ...], as_json: bool) -> None:
    """Check spec files as ``run`` would before training: every field and training override against its range,
    every plugin name, the catalogue (it must load, with valid motors); print the resolved spec. Several files:
    each is checked and reported; exit 2 when any is invalid (one line per bad file)."""
    results: dict[str, Any] = {}
    bad = 0
    for path in spec_paths:
        try:
            results[path] = _validated(path).to_dict()
        except GlamdringError as exc:
            if debugging():
                raise
            bad += 1
            click.echo(f"error: {one_line(exc)}", err=True)
            results[path] = {"error": one_line(exc)}
    if as_json:
        echo_json(results[spec_paths[0]] if len(spec_paths) == 1 else results)
    else:
        for path, data in results.items():
            if "error" in data:
                continue
            click.echo(f"{path}: ok")
            if len(spec_paths) == 1:
                click.echo(dump_toml(spec_to_toml_dict(api.load_spec(path))))
    if bad:
        raise SystemExit(2)


def _validated(path: str) -> Any:
    """The spec at ``path`` after every check ``run`` makes before training."""

    spec = api.load_spec(path)
    load_catalog(spec.catalog.name)
    api.resolve_run(spec, api.RunOptions())
    init = spec.training.init
    if init not in ("prior", "scratch"):
        from glamdring_core.training.prior import PRIOR_FILE  # deferred: torch (the training stack)

        if not (Path(init) / PRIOR_FILE).is_file():
            raise SpecError(path, "training.init", init, '"prior", "scratch" or a glamdring pretrain output directory',
                            f"no {PRIOR_FILE} there")
    return spec


@main.command("init")
@click.argument("path", metavar="SPEC.toml", type=click.Path(dir_okay=False), callback=nonempty_path)
@click.option("--from", "template", default="default", show_default=True,
              help="The bundled spec to start from (glamdring run NAME runs one as it is).")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
@handle_errors
def init_cmd(path: str, template: str, force: bool) -> None:
    """Write a commented spec file to edit: every section with its units and defaults (a copy of a bundled spec).
    ``glamdring validate SPEC.toml`` checks it; ``glamdring run SPEC.toml`` runs it."""

    names = bundled_spec_names()
    if template not in names:
        raise click.BadParameter(f"{template!r} is not a bundled spec ({', '.join(names)})", param_hint="--from")
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not force:
        raise click.BadParameter(f"{path} exists (--force overwrites it)", param_hint="SPEC.toml")
    header = (f"# A glamdring spec, from the bundled '{template}' spec. Edit it, then:\n"
              f"#   glamdring validate {target.name}   (checks every field against its range)\n"
              f"#   glamdring run {target.name} --out runs/{target.stem}\n")
    write_text(target, header + bundled_spec(template).read_text())
    click.echo(str(target))


@main.command("run")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend plugin (mujoco|pybullet|...).")
@click.option("--objective", default=None,
              help="Design objective: any registered one (glamdring plugins; built in: speed, cot, payload); "
                   "overrides [task] objective.")
@click.option("--preset", type=click.Choice(list(PRESETS)), default=None, help="Training budget (overrides [training] preset).")
@click.option("--out", type=click.Path(file_okay=False), default=None, callback=nonempty_path,
              help="Run directory (default runs/<spec name>).")
@click.option("--seed", type=click.IntRange(0, 2**32 - 1), default=None, help="Seed (overrides [search] seed).")
@click.option("--executor", default=None,
              help="Executor plugin for group trainings: local | ray (default: [search] executor, else ray with a "
                   "Ray address, else local).")
@click.option("--workers", type=click.IntRange(1, 256), default=None,
              help="Parallel group trainings (default: CPU cores; on a Ray cluster: most tasks in flight, default all).")
@click.option("--ray-address", default=None,
              help="Ray cluster to train on: auto | HOST:PORT | ray://HOST:PORT | local (default: [search] "
                   "ray_address, else $RAY_ADDRESS, else a Ray started here). Implies --executor ray.")
@click.option("--ray-cpus-per-task", type=click.FloatRange(0, 1024, min_open=True), default=None,
              help="CPUs Ray reserves per group training; torch uses as many threads (default: [search] "
                   "ray_cpus_per_task, else 1).")
@click.option("--ray-resource", "ray_resources", multiple=True, metavar="NAME[=AMOUNT]",
              help="Custom Ray resource every group task needs (repeatable).")
@click.option("--ray-retries", type=click.IntRange(0, 100), default=None,
              help="Re-runs of a group task whose worker or node died (default 3).")
@click.option("--k", "k", type=click.IntRange(1, 1024), default=None, help="Number of variants K (overrides [search] K).")
@click.option("--init", "init", default=None, callback=nonempty_path,
              help="Initial policy: prior (default: the shipped prior when the spec lies inside its ranges), scratch "
                   "(the paper's from-scratch mode) or a glamdring pretrain output directory.")
@click.option("--pipeline", type=click.Choice(["glamdring", "paper"]), default=None,
              help="Method: glamdring (the design search, the default) or paper (Algorithm 1 as written: bounded "
                   "increments from scratch, cheapest covering motors; overrides [search] pipeline).")
@click.option("--quiet", is_flag=True, help="No progress display.")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON object (status, design, metrics, result, out, files) instead of the summary.")
def run_cmd(spec_path: str, backend: str, objective: str | None, preset: str | None, out: str | None, seed: int | None,
            executor: str | None, workers: int | None, ray_address: str | None, ray_cpus_per_task: float | None,
            ray_resources: tuple[str, ...], ray_retries: int | None, k: int | None, init: str | None,
            pipeline: str | None, quiet: bool, as_json: bool) -> None:
    """Synthesize a robot for SPEC (a spec file, or a bundled spec's name: default, payload50, power40w): writes
    OUT/result.json; exit 0 feasible, 3 infeasible, 2 bad input."""
    if pipeline == "paper" and init not in (None, "scratch"):
        raise click.UsageError(f"--init {init} with --pipeline paper: the paper's pipeline trains from scratch")
    try:
        spec = api.resolve_spec(spec_path, objective=objective, preset=preset, seed=seed, k=k, init=init,
                                pipeline=pipeline)
        dropped = dropped_budget_overrides(api.load_spec(spec_path), preset)
        if dropped:
            click.echo(f"note: --preset {preset} replaces the spec's budget overrides {', '.join(dropped)}", err=True)
        options = api.RunOptions(backend=backend, executor=executor, workers=workers,
                                 out=str(Path("runs") / Path(spec_path).stem) if out is None else out,
                                 ray_address=ray_address, ray_cpus_per_task=ray_cpus_per_task,
                                 ray_resources=ray_resources, ray_max_retries=ray_retries)
        api.resolve_run(spec, options)
        click.echo(f"glamdring {__version__}: spec {spec_path} resolved (backend {backend}, objective "
                   f"{spec.task.objective}, preset {spec.training.preset}, K={spec.k}, out {options.out})", err=True)
        outcome = api.run_synthesis(spec, options, progress=not quiet)
    except GlamdringError as exc:
        fail(exc)
    if as_json:
        echo_json(_run_json(outcome))
    else:
        click.echo(outcome.summary)
    raise SystemExit(0 if outcome.feasible else 3)


#: Bundle files ``run --json`` lists under ``files`` when they exist (name → file).
RUN_FILES = {"result": "result.json", "report": "report.md", "report_html": "report.html",
             "robot_mjcf": "robot.xml", "robot_urdf": "robot.urdf", "policy_onnx": "policy.onnx",
             "policy_weights": "policy.safetensors", "policy_sb3": "policy.zip", "video": "gait.mp4",
             "front": "front.json", "manifest": "manifest.json"}


def _run_json(outcome: Any) -> dict[str, Any]:
    """``glamdring run --json``'s object: the verdict, the design and its metrics as in result.json, and absolute
    paths of the result and the bundle's files."""
    result = outcome.result.to_dict()
    path = outcome.result_path.resolve()
    out = path.parent
    return {"status": result["status"], "feasible": outcome.feasible, "design": result.get("design"),
            "metrics": result.get("metrics"), "reasons": result.get("reasons"), "result": str(path),
            "out": str(out), "files": {k: str(out / f) for k, f in RUN_FILES.items() if (out / f).is_file()}}


def _add_subcommands() -> None:
    """Attach the command groups that live in their own modules (one module per area)."""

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
    ("prior", ("pretrain", "map_cmd")),
    ("manifest", ("manifest_cmd",)),
]

_add_subcommands()
