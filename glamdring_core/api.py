"""Python API mirroring the CLI. The CLI is a thin layer over these functions; they take and return attrs objects
and raise :class:`glamdring_core.base.errors.GlamdringError` subclasses for bad input.

A notebook session (docs/api.md): ``spec = load_spec(...)``; ``bounds(spec)``; ``sample(spec)``;
``model(spec, 0.3, 0.3)``; ``run_synthesis(...)``; ``result = load_result(DIR)``; ``evaluate(DIR)``;
``figures(DIR)`` — matplotlib ``Figure`` objects that display inline; nothing here chooses a matplotlib backend.
"""

from __future__ import annotations

import contextlib
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import attrs
import click

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.atomic_io import RunLock, check_out_path, read_json, write_json, write_text
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.limits import CLI, check_api
from glamdring_core.base.schemas import FRONT
from glamdring_core.builtin.executors import RaySettings, parse_ray_address, parse_resource, ray_settings
from glamdring_core.bundle import manifest
from glamdring_core.bundle.deploy import Controller
from glamdring_core.bundle.load import load_result as _load
from glamdring_core.bundle.load import result_layout
from glamdring_core.extend import registry as plugins
from glamdring_core.report import plots
from glamdring_core.report.front_plot import plot_pareto
from glamdring_core.report.html import write_html
from glamdring_core.report.markdown import render_report
from glamdring_core.robot.design import Morphology, nominal_actuators
from glamdring_core.robot.family import family_for
from glamdring_core.spec.fingerprint import check_run_dir
from glamdring_core.spec.loader import Spec, load_spec, override
from glamdring_core.spec.loader import override as _override
from glamdring_core.spec.resolved import dump_toml, spec_to_toml_dict
from glamdring_core.training.log import plot_groups
from glamdring_core.training.policy_files import load_policy

__all__ = ["load_spec", "resolve_spec", "list_plugins", "resolve_run", "RunOptions", "run_synthesis",
           "train_one_group", "regenerate_report", "bounds", "sample", "model", "evaluate", "load_result", "figures",
           "controller"]


@attrs.frozen
class RunOptions:
    """Command-line choices of a synthesis run that are not part of the spec."""

    backend: str = "mujoco"
    executor: str | None = None
    """Executor plugin of the group trainings; None → the spec's ``[search] executor``, else ``ray`` when a Ray
    address is given (here or in the spec), else ``local``."""
    workers: int | None = None
    out: str = "runs/default"
    ray_address: str | None = None
    """Ray cluster to join (``auto``, ``HOST:PORT``, ``ray://HOST:PORT``; ``local`` = a Ray started here); None →
    the spec's ``[search] ray_address``, else ``$RAY_ADDRESS``, else a Ray started here (docs/distributed.md)."""
    ray_cpus_per_task: float | None = None
    """CPUs per group training on Ray; None → the spec's ``[search] ray_cpus_per_task``, else 1."""
    ray_resources: tuple[str, ...] = ()
    """Custom Ray resources every group task needs, each ``NAME`` or ``NAME=AMOUNT``."""
    ray_max_retries: int | None = None
    """Re-runs of a group task whose worker or node died; None → 3."""

    def executor_name(self, spec: Spec) -> str:
        """The executor of the run: this option, else the spec's, else ``ray`` when a Ray address is given, else
        ``local``. A Ray address on the command line with another executor raises :class:`GlamdringError`."""

        name = self.executor or spec.search.executor
        if name is None:
            name = "ray" if self.ray_address or spec.search.ray_address else "local"
        if self.ray_address is not None and name != "ray":
            raise GlamdringError(f"--ray-address {self.ray_address} needs --executor ray (the executor is {name!r})")
        return name

    def ray_settings(self, spec: Spec) -> Any:
        """The :class:`~glamdring_core.builtin.executors.RaySettings` of the run: options beat the spec, which
        beats Ray's own ``RAY_ADDRESS`` (read when the executor connects). Malformed values raise
        :class:`GlamdringError` naming the option or spec field."""

        s = spec.search
        if self.ray_address is not None:
            address = parse_ray_address(self.ray_address, "--ray-address")
        else:
            address = parse_ray_address(s.ray_address, f"{spec.source or '<spec>'}: search.ray_address")
        return RaySettings(address=address, cpus_per_task=self.ray_cpus_per_task or s.ray_cpus_per_task or 1.0,
                           resources=tuple(parse_resource(r) for r in self.ray_resources),
                           max_retries=3 if self.ray_max_retries is None else self.ray_max_retries)


def resolve_spec(path: str | Path, *, objective: str | None = None, preset: str | None = None,
                 seed: int | None = None, k: int | None = None, init: str | None = None,
                 pipeline: str | None = None) -> Spec:
    """Load a spec file and apply CLI overrides (CLI beats spec; ``pipeline = "paper"`` fixes what the paper's
    pipeline fixes, :mod:`glamdring_core.spec.pipeline`)."""
    return override(load_spec(path), objective=objective, preset=preset, seed=seed, k=k, init=init,
                    pipeline=pipeline)


def list_plugins() -> dict[str, Any]:
    """Every installed plugin with its version and what it registers, and every registered name by kind."""
    regs = plugins.registries()
    versions = plugins.plugin_versions()
    by_plugin: dict[str, dict[str, list[str]]] = {}
    by_kind: dict[str, list[dict[str, str]]] = {}
    for kind, reg in regs.items():
        by_kind[kind] = []
        for entry in reg:
            by_kind[kind].append({"name": entry.name, "plugin": entry.plugin})
            by_plugin.setdefault(entry.plugin, {}).setdefault(kind, []).append(entry.name)
    plugin_list = [
        {"name": name, "distribution": versions.get(name, "(not installed)"), "registers": by_plugin.get(name, {})}
        for name in sorted(set(by_plugin) | set(versions))
    ]
    return {"plugins": plugin_list, "by_kind": by_kind}


def resolve_run(spec: Spec, options: RunOptions) -> dict[str, Any]:
    """Resolve every plugin a run needs (unknown names raise with the available list) and check the numeric run
    options against their ranges (:data:`glamdring_core.base.limits.CLI`) before any work starts."""

    for key, value in (("run --workers", options.workers), ("run --ray-cpus-per-task", options.ray_cpus_per_task),
                       ("run --ray-retries", options.ray_max_retries)):
        if value is not None:
            CLI[key].check(value, key.split(" ", 1)[1])
    regs = plugins.registries()
    resolved = {
        "simulator": regs["simulator"].entry(options.backend),
        "objective": regs["objective"].entry(spec.task.objective),
        "executor": regs["executor"].entry(options.executor_name(spec)),
        "sampler": regs["sampler"].entry(spec.search.sampler),
    }
    if not spec.catalog.name.endswith(".toml"):
        resolved["catalog"] = regs["catalog"].entry(spec.catalog.name)
    if options.executor_name(spec) == "ray":
        resolved["ray"] = options.ray_settings(spec)  # the form of address and resources, before any work
    return resolved


def prepare_run_dir(spec: Spec, options: RunOptions) -> Path:
    """Create the run directory and write the resolved spec (``spec.resolved.toml``) and run options into it."""

    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "spec.resolved.toml", dump_toml(spec_to_toml_dict(spec)))
    write_json(out / "run_options.json", attrs.asdict(options))
    return out


def run_synthesis(spec: Spec, options: RunOptions, progress: bool = True):
    """Run Algorithm 1 for ``spec``; returns an outcome with ``feasible`` and ``summary``.

    The run directory is locked for the run (a second run on it fails at once, :class:`~glamdring_core.base.atomic_io.
    RunLock`) and its fingerprint is checked before anything is written into it."""
    from glamdring_core.pipeline.synthesis import synthesize  # deferred: torch (the training stack)

    out = check_out_path(options.out)
    with RunLock(out):
        check_run_dir(out, spec, options.backend)
        prepare_run_dir(spec, options)
        log = None
        if progress:

            log = lambda msg: click.echo(msg, err=True)  # noqa: E731


        executor = options.executor_name(spec)
        # the settings every RayExecutor the synthesis makes uses (its factory takes only ``workers``)
        with ray_settings(options.ray_settings(spec)) if executor == "ray" else contextlib.nullcontext():
            return synthesize(spec, out, backend=options.backend, executor=executor, workers=options.workers,
                              progress=progress, log=log)




def train_one_group(spec: Spec, out: Path, group: int, backend: str = "mujoco", progress: bool = True) -> dict[str, Any]:
    """Train group ``group`` of the spec's variants alone (resuming from its checkpoint) and evaluate its variants."""

    from glamdring_core.pipeline.context import Context  # deferred: torch (the training stack)
    from glamdring_core.pipeline.synthesis import (  # deferred: torch (the training stack)
        group_job,
        stage_bounds,
        stage_candidates,
    )
    from glamdring_core.training.group_job import evaluate_job  # deferred: torch (the training stack)
    from glamdring_core.training.group_training import train_group  # deferred: torch (the training stack)

    plugins.registry("simulator").get(backend)
    check_out_path(out)
    ctx = Context.create(spec, out, backend, progress=progress)
    check_run_dir(ctx.out, ctx.spec, ctx.backend)
    bounds = stage_bounds(ctx)
    if spec.screen > 0:  # the design search's candidates are screened from the init policy, as `run` does
        from glamdring_core.training.prior import resolve_init  # deferred: torch (the training stack)

        ctx = attrs.evolve(ctx, init=resolve_init(spec, bounds))
    variants, _ = stage_candidates(ctx, bounds, lambda _: None)
    groups = sorted({v.group for v in variants})
    if group not in groups:
        raise GlamdringError(f"--group {group}: allowed 0..{groups[-1]} ({len(groups)} groups of {spec.search.group_size})")
    job = attrs.evolve(group_job(ctx, group, variants, bounds), resume_checkpoint=True)

    group_files = [f"groups/{Path(job.out_dir).name}/{n}" for n in manifest.SUB_ARTEFACTS]
    if manifest.read_manifest(ctx.out) is not None:  # a finished run: its group policies must be the ones it wrote
        manifest.verify_bundle(ctx.out, group_files, missing_ok=True)
    t0 = time.time()
    directory = train_group(job)
    manifest.refresh(ctx.out, group_files)
    policy, meta = load_policy(directory)
    metrics = evaluate_job(job, policy)
    write_json(directory / "evaluation.json", [m.to_dict() for m in metrics])
    members = [v for v in variants if v.group == group]
    return {
        "group": group, "timesteps": int(meta.get("num_timesteps", 0)),
        "wall_seconds": float(meta.get("wall_seconds", time.time() - t0)),
        "variants": [{"index": v.index, "l_upper": v.l_upper, "l_lower": v.l_lower, "metrics": m.to_dict()}
                     for v, m in zip(members, metrics, strict=True)],
    }


def regenerate_report(directory: Path) -> list[Path]:
    """Rewrite ``report.md``, ``report.html``, ``variants.png``, ``envelopes.png`` and (when the groups'
    ``training.json`` are there) ``training.png`` of a run directory from ``result.json``."""
    from glamdring_core.pipeline.bundle_writer import chosen_refinement  # deferred: torch (the training stack)

    result = load_result(directory)
    spec = result.spec
    catalog = load_catalog(spec["catalog"]["name"])
    design = result.design
    joint_types = result_layout(result).joint_types
    if design:
        acts = {j: catalog.get(design.actuators[j]) for j in joint_types}
        selected = design.variant
    else:
        acts = {j: catalog.strongest() for j in joint_types}
        selected = None
    t = spec["task"]
    written = [
        plots.plot_variants(directory / "variants.png", result.variants, t["v_min"], t["v_max"], t["p_max"], selected),
        plots.plot_envelopes(directory / "envelopes.png", result.variants, acts, spec["catalog"]["margin"], selected,
                             chosen_refinement(result), catalog=catalog),
    ]
    if result.robustness:
        written.append(plots.plot_robustness(directory / "robustness.png", result.robustness, t["v_min"], t["v_max"],
                                             t["p_max"]))
    if result.screen is not None and (directory / "front.json").is_file():

        written.append(plot_pareto(directory / "pareto.png", read_json(directory / "front.json", FRONT), result))
    from glamdring_core.pipeline.bundle_writer import group_training_logs  # deferred: torch (the training stack)

    logs = group_training_logs(directory)
    if logs:
        written.append(plot_groups(directory / "training.png", logs))
    if result.gait is not None and (directory / "policy.safetensors").exists():
        from glamdring_core.verify.bundle_evaluation import gait_trace  # deferred: torch (the training stack)

        _, trace = gait_trace(directory)
        g = result.gait
        written.append(plots.plot_gait(directory / "gait.png", trace, legs=result_layout(result).legs,
                                       title=f"Selected design: nearest gait {g.nearest} (distance {g.distance:.3f})"))
    media = tuple(name for name in ("gait.gif", "gait.mp4") if (directory / name).is_file())
    write_text(directory / "report.md", render_report(result, media))
    written.append(directory / "report.md")

    written.append(write_html(result, directory))
    return written


def bounds(spec: Spec) -> Any:
    """The admissible link box 𝓛 of ``spec`` (:class:`~glamdring_core.robot.design.LinkBounds`, m)."""

    return family_for(spec.robot, spec.source).link_bounds(spec.body.to_body(), load_catalog(spec.catalog.name),
                                                           spec.task.payload_mass)


def sample(spec: Spec, k: int | None = None, seed: int | None = None) -> list[Any]:
    """The spec's Latin-hypercube variants as the paper's pipeline (``[search] screen = 0``) samples them:
    :class:`~glamdring_core.pipeline.context.Variant` (link lengths m, group, PD gains with the nominal motors, stance
    pose), without writing anything. With a design search the trained variants are the screen's candidates instead
    (``variants.json`` of a run). A ``k`` that ``[search] group_size`` does not divide is grouped by their greatest
    common divisor: groups only matter to training, not to the sample."""

    from glamdring_core.pipeline.context import Context  # deferred: torch (the training stack)
    from glamdring_core.pipeline.synthesis import stage_bounds, stage_variants  # deferred: torch (the training stack)

    k = None if k is None else check_api("sample", "k", k)
    seed = None if seed is None else check_api("sample", "seed", seed)
    if k is not None and k % spec.search.group_size:
        spec = attrs.evolve(spec, search=attrs.evolve(spec.search, group_size=math.gcd(k, spec.search.group_size)))
    s = _override(spec, seed=seed, k=k) if (k is not None or seed is not None) else spec
    with tempfile.TemporaryDirectory() as tmp:
        ctx = Context.create(s, Path(tmp))
        return stage_variants(ctx, stage_bounds(ctx))


def model(spec: Spec, upper: float, lower: float, actuators: dict[str, str] | None = None) -> Any:
    """The :class:`~glamdring_core.robot.description.RobotDescription` of one body of ``spec`` (link lengths in m),
    with the spec's trunk and payload, PD gains tuned for the motors (catalogue names per joint type; default the
    nominal, strongest ones). ``desc.to_mjcf(standalone=True)`` / ``desc.to_urdf()`` write it."""

    upper, lower = check_api("model", "upper", upper), check_api("model", "lower", lower)

    family = family_for(spec.robot, spec.source)
    acts: Any = nominal_actuators(family.joint_types, spec.catalog.name)
    if actuators:
        cat = load_catalog(spec.catalog.name)
        acts = {j: cat.get(n) for j, n in actuators.items()}
    morph, body, payload = Morphology(upper, lower), spec.body.to_body(), float(spec.task.payload_mass)
    gains = family.tune_pd(morph, payload, body, {j: float(acts[j].mass) for j in family.joint_types})
    return family.build(morph, body, acts, payload, gains, family.stance(morph).as_tuple())


def load_result(directory: str | Path) -> Any:
    """A run directory's ``result.json`` as a typed :class:`~glamdring_core.bundle.record.RunResult`."""

    return _load(directory)


def evaluate(directory: str | Path, backend: str = "mujoco", payload: float | None = None,
             seconds: float | None = None, policy_format: str = "onnx") -> dict[str, Any]:
    """Re-evaluate a saved design in any engine (``glamdring evaluate``): the ``result.json`` metrics keys;
    ``policy_format`` ``onnx`` (the shipped actor) or ``torch``."""
    from glamdring_core.verify.bundle_evaluation import evaluate_bundle  # deferred: torch (the training stack)

    plugins.registry("simulator").get(backend)
    return evaluate_bundle(directory, backend, payload, seconds, policy_format)


def controller(directory: str | Path) -> Any:
    """The bundle's deployable :class:`~glamdring_core.bundle.deploy.Controller` (no torch needed)."""

    return Controller.from_bundle(directory)


def figures(directory: str | Path) -> dict[str, Any]:
    """A run directory's figures as matplotlib ``Figure`` objects (variants, envelopes, training, gait; no backend is
    chosen, nothing is written): ``figures(DIR)["variants"]`` shows inline in a notebook."""
    from glamdring_core.pipeline.bundle_writer import (  # deferred: torch (the training stack)
        chosen_refinement,
        group_training_logs,
    )

    d = Path(directory)
    result = load_result(d)
    spec, design, t = result.spec, result.design, result.spec["task"]
    catalog = load_catalog(spec["catalog"]["name"])
    joint_types = result_layout(result).joint_types
    if design:
        acts = {j: catalog.get(design.actuators[j]) for j in joint_types}
    else:
        acts = {j: catalog.strongest() for j in joint_types}
    selected = design.variant if design else None
    out = {
        "variants": plots.plot_variants(None, result.variants, t["v_min"], t["v_max"], t["p_max"], selected),
        "envelopes": plots.plot_envelopes(None, result.variants, acts, spec["catalog"]["margin"], selected,
                                          chosen_refinement(result), catalog=catalog),
    }
    logs = group_training_logs(d)
    if logs:
        out["training"] = plot_groups(None, logs)
    if result.gait is not None and (d / "policy.safetensors").exists():
        from glamdring_core.verify.bundle_evaluation import gait_trace  # deferred: torch (the training stack)

        _, trace = gait_trace(d)
        out["gait"] = plots.plot_gait(None, trace, legs=result_layout(result).legs,
                                      title=f"Selected design: nearest gait {result.gait.nearest} "
                                            f"(distance {result.gait.distance:.3f})")
    return out
