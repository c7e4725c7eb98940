"""``glamdring train``, ``evaluate``, ``report`` and ``render``: one group's training, re-evaluating a bundle,
regenerating its report, a video of its gait."""

from __future__ import annotations

from pathlib import Path

import click

from glamdring_core import api
from glamdring_core.api import figures, regenerate_report
from glamdring_core.base.errors import FieldError
from glamdring_core.base.figures import finish
from glamdring_core.cli.common import echo_json, handle_errors, nonempty_path, spec_file
from glamdring_core.cli.options import bounded
from glamdring_core.extend import registry as plugins
from glamdring_core.report.video import render_bundle
from glamdring_core.spec.presets import PRESETS


@click.command("train")
@click.argument("spec_path", metavar="SPEC", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--group", type=bounded("train --group"), default=0, show_default=True, help="Group index to train.")
@click.option("--preset", type=click.Choice(list(PRESETS)), default=None, help="Training budget.")
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend plugin (mujoco|pybullet|...).")
@click.option("--out", type=click.Path(file_okay=False), default=None, callback=nonempty_path,
              help="Run directory (default runs/<spec>).")
@click.option("--seed", type=bounded("train --seed"), default=None, help="Seed (overrides [search] seed).")
@click.option("--json", "as_json", is_flag=True, help="Print the group's evaluation as JSON.")
@click.option("--quiet", is_flag=True, help="No progress display.")
@handle_errors
def train(spec_path: str, group: int, preset: str | None, backend: str, out: str | None, seed: int | None,
          as_json: bool, quiet: bool) -> None:
    """Train one group's CPG policy alone (resumes from its last checkpoint) and evaluate its variants."""

    spec = api.resolve_spec(spec_path, preset=preset, seed=seed)
    report = api.train_one_group(spec, Path(out or Path("runs") / Path(spec_path).stem), group, backend,
                                 progress=not (as_json or quiet))
    if as_json:
        echo_json(report)
        return
    click.echo(f"group {group}: {report['timesteps']:,} steps in {report['wall_seconds']:.0f} s")
    for v in report["variants"]:
        m = v["metrics"]
        click.echo(f"  variant {v['index']}: l = ({v['l_upper']:.3f}, {v['l_lower']:.3f}) m  v̄ = {m['velocity']:.3f} m/s  "
                   f"upright = {m['upright']}  max P = {m['max_actuator_power']:.1f} W")


@click.command("evaluate")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--backend", default="mujoco", show_default=True, help="Simulator backend (mujoco|pybullet|...).")
@click.option("--payload", type=bounded("evaluate --payload"), default=None, help="Payload (kg) instead of the spec's.")
@click.option("--seconds", type=bounded("evaluate --seconds"), default=None, help="Evaluation length (s).")
@click.option("--runtime", "policy_format", type=click.Choice(["onnx", "torch"]), default="onnx", show_default=True,
              help="onnx: the shipped policy.onnx (what glamdring_core.bundle.deploy runs); torch: the weights as synthesis ran them.")
@click.option("--policy", "policy_alias", type=click.Choice(["onnx", "torch"]), default=None, hidden=True,
              help="Old name of --runtime.")
@click.option("--randomize", is_flag=True,
              help="Randomised evaluation: --episodes rollouts with random friction, masses, motor strength, PD gains, "
                   "latency, observation noise and pushes (ranges in the output; docs/robustness.md).")
@click.option("--episodes", type=bounded("evaluate --episodes"), default=16, show_default=True,
              help="Episodes of --randomize.")
@click.option("--seed", type=bounded("evaluate --seed"), default=0, show_default=True,
              help="Seed of the --randomize draws.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (metrics as in result.json).")
@handle_errors
def evaluate(run_dir: str, backend: str, payload: float | None, seconds: float | None, policy_format: str,
             policy_alias: str | None, randomize: bool, episodes: int, seed: int, as_json: bool) -> None:
    """Re-evaluate a saved design in any engine; prints the same metrics as result.json (with --randomize: the
    success rate and spread over randomised episodes)."""
    policy_format = policy_alias or policy_format
    from glamdring_core.verify.bundle_evaluation import evaluate_bundle  # deferred: torch (the training stack)

    plugins.registry("simulator").get(backend)
    if randomize:
        from glamdring_core.verify.robustness import bundle_robustness  # deferred: torch (the training stack)

        if payload is not None or seconds is not None:
            raise FieldError("<cli>", "--payload" if payload is not None else "--seconds",
                             payload if payload is not None else seconds, "not with --randomize",
                             "the randomised evaluation draws the payload and uses the bundle's window")
        rob = bundle_robustness(run_dir, backend, episodes, seed, policy_format)
        if as_json:
            echo_json(rob)
            return
        cot = "n/a" if rob["cot_median"] is None else f"{rob['cot_median']:.3f}"
        click.echo(f"{backend}, {episodes} randomised episodes: success rate {rob['success_rate']:.2f}, "
                   f"v̄ p10 {rob['velocity_p10']:.3f} / median {rob['velocity_median']:.3f} m/s, "
                   f"peak actuator power p90 {rob['power_p90']:.1f} W, CoT median {cot}, falls {rob['falls']}")
        return
    res = evaluate_bundle(run_dir, backend, payload, seconds, policy_format)
    if as_json:
        echo_json(res)
        return
    m = res["metrics"]
    cot = f"{m['cot']:.3f}" if m["cot"] is not None else "n/a"
    click.echo(f"{backend}: v̄ = {m['velocity']:.3f} m/s, upright = {m['upright']}, CoT = {cot}, "
               f"max actuator power = {m['max_actuator_power']:.1f} W, payload margin = {m['payload_margin']:.1f} kg")


@click.command("report")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--format", "formats", type=click.Choice(["html", "pdf", "svg"]), multiple=True,
              help="html: the self-contained report.html (always rewritten with report.md; its path is printed); "
                   "pdf, svg: also write every figure, the gait included, in that vector format (repeatable). PNG "
                   "is always written.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object: the files written ({\"files\": [...]}).")
@handle_errors
def report(run_dir: str, formats: tuple[str, ...], as_json: bool) -> None:
    """Regenerate report.md, report.html (one self-contained page: figures and gait video embedded) and every plot
    they show from the run directory's result.json."""

    written = [str(p) for p in regenerate_report(Path(run_dir))]
    for fmt in formats:
        if fmt == "html":
            continue  # regenerate_report wrote report.html (listed above)
        for name, fig in figures(Path(run_dir)).items():
            path = Path(run_dir) / f"{name}.{fmt}"
            finish(fig, path, dpi=fig.dpi)
            written.append(str(path))
    if as_json:
        echo_json({"files": [str(Path(p).resolve()) for p in written]})
    else:
        for p in written:
            click.echo(p)


@click.command("render")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--out", "out", type=click.Path(dir_okay=False), default=None,
              help="Video file, .mp4 or .gif (default DIR/gait.mp4).")
@click.option("--seconds", type=bounded("render --seconds"), default=10.0, show_default=True, help="Length of the replay (s).")
@click.option("--backend", "engine", type=click.Choice(["auto", "mujoco", "pybullet"]), default="auto", show_default=True,
              help="Renderer: auto = MuJoCo offscreen (EGL/OSMesa) where available, else PyBullet's software renderer.")
@click.option("--engine", "engine_alias", type=click.Choice(["auto", "mujoco", "pybullet"]), default=None, hidden=True,
              help="Old name of --backend.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (video path, length, frame rate, size).")
@handle_errors
def render(run_dir: str, out: str | None, seconds: float, engine: str, engine_alias: str | None, as_json: bool) -> None:
    """Replay the selected design under its policy and write a video from a tracking camera (no display or GPU
    needed). A video inside DIR is embedded in DIR/report.html (and linked from DIR/report.md)."""
    engine = engine_alias or engine

    d = Path(run_dir)
    path = Path(out) if out else d / "gait.mp4"
    res = render_bundle(d, path, seconds=seconds, engine=engine)
    if path.resolve().parent == d.resolve():
        regenerate_report(d)
    if as_json:
        echo_json(res)
        return
    click.echo(f"wrote {res['video']}: {res['seconds']:.1f} s at {res['fps']:.0f} fps, {res['size'][0]}×{res['size'][1]} "
               f"px, renderer {res['renderer']}")
