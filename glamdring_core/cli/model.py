"""CLI: ``model`` (write a variant's MJCF/URDF) and ``crosscheck`` (MuJoCo vs PyBullet on one variant)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from glamdring_core.actuators.catalog import load_catalog
from glamdring_core.base.atomic_io import clean_json, refuse_nul, refuse_special, write_text
from glamdring_core.base.errors import GlamdringError, SpecError
from glamdring_core.cli.common import echo_json, fail, nonempty_path, spec_file
from glamdring_core.cli.options import bounded
from glamdring_core.robot.design import Morphology, nominal_actuators
from glamdring_core.robot.family import family_for
from glamdring_core.spec.loader import load_spec


def _description(spec_path: str, upper: float, lower: float, actuators: str | None):

    spec = load_spec(spec_path)
    body = spec.body.to_body()
    payload = float(spec.task.payload_mass)
    catalog = spec.catalog.name

    family = family_for(spec.robot, spec.source)
    acts = nominal_actuators(family.joint_types, catalog)
    if actuators:

        names = [a.strip() for a in actuators.split(",")]
        jts = tuple(family.joint_types)
        if len(names) != len(jts):
            raise SpecError("<cli>", "--actuators", actuators, f"{len(jts)} catalogue names: {','.join(jts)}")
        cat = load_catalog(catalog)
        acts = dict(zip(jts, (cat.get(n) for n in names), strict=True))
    morph = Morphology(upper, lower)
    pd = family.tune_pd(morph, payload, body, {j: float(acts[j].mass) for j in family.joint_types})
    return family.build(morph, body, acts, payload, pd, family.stance(morph).as_tuple())


def _outside_note(spec_path: str, upper: float, lower: float) -> str | None:
    """Why (l_upper, l_lower) is not a body the synthesis of SPEC could return, or None when it could."""

    spec = load_spec(spec_path)

    family = family_for(spec.robot, spec.source)
    box = family.link_bounds(spec.body.to_body(), load_catalog(spec.catalog.name), float(spec.task.payload_mass))
    why = []
    if not box.upper[0] <= upper <= box.upper[1]:
        why.append(f"l_upper = {upper:g} m is outside [{box.upper[0]:.3f}, {box.upper[1]:.3f}] m")
    if not box.lower[0] <= lower <= box.lower[1]:
        why.append(f"l_lower = {lower:g} m is outside [{box.lower[0]:.3f}, {box.lower[1]:.3f}] m")
    if not family.admissible(upper, lower):
        why.append(family.rules.explain(upper, lower))
    if not why:
        return None
    return (f"note: this body is not admissible for {spec_path} ({'; '.join(why)}; `glamdring bounds` shows the box): "
            "the model is written anyway")


@click.command("model")
@click.argument("spec", type=click.Path(dir_okay=False), callback=spec_file)
@click.option("--upper", type=bounded("model --upper"), required=True, help="Thigh length l_upper (m).")
@click.option("--lower", type=bounded("model --lower"), required=True, help="Shank length l_lower (m).")
@click.option("--actuators", default=None, help="Catalogue names, one per joint type of the robot, comma-separated in its joint order "
              "(default: nominal = strongest).")
@click.option("--format", "fmt", type=click.Choice(["mjcf", "urdf"]), default="mjcf", show_default=True,
              help="Robot file format: MuJoCo MJCF or URDF (PyBullet, ROS).")
@click.option("--out", type=click.Path(dir_okay=False, writable=True), default=None, callback=nonempty_path,
              help="Output file (default stdout).")
@click.option("--standalone", is_flag=True,
              help="MJCF for use without glamdring: position actuators with the PD gains, a stance keyframe, light, camera.")
@click.option("--json", "as_json", is_flag=True,
              help="With --out: print one JSON object (file, format, mass, standing height, admissibility).")
def model(spec: str, upper: float, lower: float, actuators: str | None, fmt: str, out: str | None,
          standalone: bool, as_json: bool) -> None:
    """Write the MJCF or URDF of one variant of SPEC."""
    try:
        if out:

            refuse_nul(out, "--out")
            refuse_special(Path(out))  # before any work: a FIFO or device is never replaced
        desc = _description(spec, upper, lower, actuators)
        text = desc.to_mjcf(standalone=standalone) if fmt == "mjcf" else desc.to_urdf()
        note = _outside_note(spec, upper, lower)
    except GlamdringError as exc:
        fail(exc)
        return
    if as_json and not out:
        fail(GlamdringError("model --json needs --out FILE (without it the model itself is printed)"))
    if note and not as_json:
        click.echo(note, err=True)
    if out:
        try:

            write_text(Path(out), text)
        except OSError as exc:
            fail(GlamdringError(f"{out}: cannot write the model ({exc.strerror or exc})"))
        if as_json:
            echo_json({"file": str(Path(out).resolve()), "format": fmt, "l_upper": upper, "l_lower": lower,
                       "total_mass": desc.total_mass, "standing_height": desc.standing_height,
                       "admissible": note is None, "note": note})
        else:
            click.echo(f"wrote {out} ({fmt}, total mass {desc.total_mass:.3f} kg, "
                       f"standing height {desc.standing_height:.3f} m)")
    else:
        click.echo(text, nl=False)


@click.command("crosscheck")
@click.argument("spec", metavar="SPEC|DIR", type=click.Path(), callback=spec_file)
@click.option("--upper", type=bounded("crosscheck --upper"), default=None, help="SPEC: thigh length l_upper (m).")
@click.option("--lower", type=bounded("crosscheck --lower"), default=None, help="SPEC: shank length l_lower (m).")
@click.option("--actuators", default=None,
              help="SPEC: catalogue names, one per joint type of the robot, comma-separated in its joint order.")
@click.option("--seconds", type=bounded("crosscheck --seconds"), default=5.0, show_default=True, help="Open-loop trot duration (s).")
@click.option("--json", "as_json", is_flag=True, help="Print the result dict as one JSON object.")
def crosscheck_cmd(spec: str, upper: float | None, lower: float | None, actuators: str | None, seconds: float,
                   as_json: bool) -> None:
    """Compare MuJoCo and PyBullet. DIR (a result bundle): its design and policy in both engines — velocity, CoT,
    power, both payload margins and the verdict side by side. SPEC with --upper/--lower: one variant under the same
    open-loop trot."""
    from glamdring_core.verify.open_loop_crosscheck import crosscheck  # deferred: torch (the training stack)

    if Path(spec).is_dir():
        _crosscheck_bundle(spec, as_json)
        return
    if upper is None or lower is None:
        fail(GlamdringError(f"crosscheck {spec}: a spec needs --upper and --lower (m); a result bundle directory "
                            "needs neither"))
        return
    try:
        res = crosscheck(_description(spec, upper, lower, actuators), seconds=seconds)
    except GlamdringError as exc:
        fail(exc)
        return
    if as_json:

        click.echo(json.dumps(clean_json(res), allow_nan=False))
        return
    keys = ("standing_height", "velocity", "mean_actuator_power")
    click.echo(f"{'quantity':<22}{'mujoco':>12}{'pybullet':>12}{'tolerance':>12}")
    for k in keys:
        click.echo(f"{k:<22}{res['mujoco'][k]:>12.4f}{res['pybullet'][k]:>12.4f}{res['tolerances'][k]:>12}")
    click.echo(f"ok: {res['ok']}")


def _crosscheck_bundle(directory: str, as_json: bool) -> None:
    """``glamdring crosscheck DIR``: the bundle's design in both engines (:mod:`glamdring_core.verify.policy_crosscheck`)."""
    from glamdring_core.verify.policy_crosscheck import (  # deferred: torch (the training stack)
        ENGINES,
        crosscheck_bundle,
    )

    try:
        res = crosscheck_bundle(directory)
    except GlamdringError as exc:
        fail(exc)
        return
    if as_json:
        echo_json(res)
        return

    def cell(v: object) -> str:
        return "n/a" if v is None else f"{v:.3f}" if isinstance(v, float) else str(v)

    a, b = ENGINES
    click.echo(f"{'quantity':<22}{a:>12}{b:>12}{'gap':>10}{'tolerance':>11}")
    for k in ("velocity", "cot", "max_actuator_power", "payload_margin", "payload_margin_sim", "feasible"):
        gap, tol = res["gaps"].get(k), res["tolerances"].get(k)
        click.echo(f"{k:<22}{cell(res[a][k]):>12}{cell(res[b][k]):>12}{cell(gap):>10}{cell(tol):>11}")
    click.echo(f"verdicts agree: {res['verdicts_agree']}")
