"""``glamdring catalog``: list, show, evaluate, plot and assign actuators of a catalogue (thin layer over
:mod:`glamdring_core.actuators`)."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from glamdring_core import actuators as act
from glamdring_core.actuators.datasheet import datasheet_check
from glamdring_core.base.errors import GlamdringError
from glamdring_core.base.figures import check_plot_path, finish, subplots
from glamdring_core.base.inputs import read_limited, short
from glamdring_core.cli.common import echo_json, handle_errors
from glamdring_core.cli.options import bounded
from glamdring_core.robot.family import default_layout

_CATALOG_OPTION = click.option(
    "--catalog", "catalog_name", default="default", show_default=True, metavar="NAME|PATH",
    help="A registered catalogue name or a path to a catalogue .toml file.",
)
_JSON_OPTION = click.option("--json", "as_json", is_flag=True, help="Print one JSON document to stdout.")


@click.group("catalog")
def catalog() -> None:
    """Actuator catalogues: torque–speed envelopes from electrical parameters."""


@catalog.command("list")
@_CATALOG_OPTION
@_JSON_OPTION
@handle_errors
def list_cmd(catalog_name: str, as_json: bool) -> None:
    """List the actuators of a catalogue (JSON: every field, sources and derived figures)."""
    cat = act.load_catalog(catalog_name)
    if as_json:
        echo_json([a.to_dict() for a in cat])
        return

    table = Table(title=f"catalogue {cat.name} ({cat.source})")
    cols = ("name", "vendor", "family", "N", "V", "stall N·m", "rated N·m", "ω₀ rad/s", "kg", "USD", "derived")
    for c in cols:
        table.add_column(c, justify="left" if c in ("name", "vendor", "family") else "right", no_wrap=True)
    for a in cat:
        table.add_row(a.name, a.vendor, a.family, f"{a.gear_ratio:g}", f"{a.voltage:g}", f"{a.stall_torque:.1f}",
                      f"{a.rated_torque:g}", f"{a.no_load_speed_model:.1f}", f"{a.mass:.3f}", f"{a.cost:g}",
                      str(len(a.derived)))
    table.caption = "ω₀ = V/Kt_joint (model no-load speed); derived = number of figures derived from published ones"
    console = Console()
    Console(width=max(console.width, 112)).print(table)  # 11 columns need ~110 characters


@catalog.command("check")
@_CATALOG_OPTION
@_JSON_OPTION
@handle_errors
def check_cmd(catalog_name: str, as_json: bool) -> None:
    """Every motor's published and derived figures and the model's error against each published point (peak torque,
    no-load speed, rated torque); exit 1 when an error is outside its tolerance."""
    rows = datasheet_check(act.load_catalog(catalog_name))
    if as_json:
        echo_json(rows)
    else:
        table = Table(title=f"catalogue {catalog_name}: the model against the published points")
        for c in ("motor", "published / derived", "point", "published", "model", "error", "tolerance",
                  "verdict"):
            table.add_column(c, justify="left" if c in ("motor", "point", "verdict") else "right", no_wrap=True)
        notes: list[str] = []
        for r in rows:
            first = (r["actuator"], f"{len(r['published'])} / {len(r['derived'])}")
            if not r["points"]:
                table.add_row(*first, "—", "", "", "", "", "no published point")
            for k, p in enumerate(r["points"]):
                verdict = "ok" if p["ok"] else "OUTSIDE"
                if p.get("why"):
                    notes.append(f"[{len(notes) + 1}] {r['actuator']} {p['point']}: {p['why']}")
                    verdict += f" [{len(notes)}]"
                table.add_row(*(first if k == 0 else ("", "")), p["point"], f"{p['published']:.4g} {p['unit']}",
                              f"{p['model']:.4g}", f"{p['rel_error']:+.1%}", f"±{p['tolerance']:.0%}", verdict)
        Console(width=max(Console().width, 112)).print(table)  # 8 columns need ~110 characters
        for n in notes:
            click.echo(n)
    if not all(r["ok"] for r in rows):
        raise SystemExit(1)


@catalog.command("show")
@click.argument("name")
@_CATALOG_OPTION
@_JSON_OPTION
@handle_errors
def show_cmd(name: str, catalog_name: str, as_json: bool) -> None:
    """Every field of one actuator, its model constants and where each figure comes from."""
    a = act.load_catalog(catalog_name).get(name)
    d = a.to_dict()
    if as_json:
        echo_json(d)
        return
    model = d.pop("model")
    derived = d.pop("derived")
    for key, value in d.items():
        mark = "  [derived]" if key in derived else ""
        click.echo(f"{key:22s} {value}{mark}")
    click.echo("model:")
    for key, value in model.items():
        click.echo(f"  {key:20s} {value:.4g}")
    if derived:
        click.echo("derived figures:")
        for key, formula in derived.items():
            click.echo(f"  {key:20s} {formula}")


def _parse_speeds(text: str) -> list[float]:
    try:
        speeds = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise GlamdringError(f"--speeds = {text!r}: expected comma-separated numbers in rad/s, e.g. 0,5,10") from None
    if not speeds or not all(np.isfinite(speeds)):
        raise GlamdringError(f"--speeds = {text!r}: expected comma-separated finite numbers in rad/s, e.g. 0,5,10")
    return speeds


@catalog.command("envelope")
@click.argument("name")
@click.option("--speeds", default="0,5,10,15,20", show_default=True, help="Comma-separated joint speeds in rad/s.")
@_CATALOG_OPTION
@_JSON_OPTION
@handle_errors
def envelope_cmd(name: str, speeds: str, catalog_name: str, as_json: bool) -> None:
    """Maximum and rated joint torque (N·m) of one actuator at the given joint speeds (rad/s)."""
    a = act.load_catalog(catalog_name).get(name)
    w = np.array(_parse_speeds(speeds))
    out = {"actuator": a.name, "speeds": w.tolist(), "max_torque": a.max_torque(w).tolist(),
           "rated_torque": a.rated_torque_at(w).tolist()}
    if as_json:
        echo_json(out)
        return
    click.echo(f"{a.name}: speed rad/s → max / rated torque N·m")
    for s, tm, tr in zip(out["speeds"], out["max_torque"], out["rated_torque"], strict=True):
        click.echo(f"  {s:8.2f}  {tm:8.2f}  {tr:8.2f}")


def plot_catalog(cat: act.Catalog, out: Path) -> Path:
    """Draw every envelope of ``cat`` on one torque–speed chart (linear axes, so the speed droop reads as the line
    it is) and save it as ``out`` (PNG, or PDF/SVG by suffix)."""
    import matplotlib  # deferred: matplotlib (drawing a figure)


    fig, ax = subplots(figsize=(7.0, 3.6), dpi=200)
    colors = [matplotlib.colormaps["tab10"](i) for i in range(10)] + ["black"]
    for k, a in enumerate(sorted(cat, key=lambda x: -x.stall_torque)):
        w = np.linspace(0.0, a.no_load_speed_model, 400)[:-1]
        style = "-" if a.family == "qdd" else "--"
        color = colors[k % len(colors)]
        ax.plot(w, a.max_torque(w), style, color=color, lw=1.3,
                label=f"{a.name}: {a.stall_torque:.1f} N·m, {a.no_load_speed_model:.1f} rad/s")
    ax.set_ylim(0.0, max(a.stall_torque for a in cat) * 1.05)
    ax.set_xlim(0.0, max(a.no_load_speed_model for a in cat) * 1.02)
    ax.set_xlabel("joint speed |q̇| (rad/s)", fontsize=8)
    ax.set_ylabel("max joint torque (N·m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(f"Torque–speed envelopes of catalogue '{cat.name}'", fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=6, frameon=False, title_fontsize=6,
              title="stall torque, no-load speed\n(solid: QDD BLDC, dashed: brushed DC)")
    fig.set_layout_engine("constrained")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    finish(fig, out, dpi=fig.dpi)
    return out


@catalog.command("plot")
@_CATALOG_OPTION
@click.option("--out", "out_path", default="catalog_envelopes.png", show_default=True, type=click.Path(dir_okay=False),
              help="PNG file to write.")
@_JSON_OPTION
@handle_errors
def plot_cmd(catalog_name: str, out_path: str, as_json: bool) -> None:
    """Plot every actuator's torque–speed envelope on one chart (PNG, or PDF/SVG by suffix)."""

    check_plot_path(out_path, "--out")
    cat = act.load_catalog(catalog_name)
    path = plot_catalog(cat, Path(out_path))
    if as_json:
        echo_json({"plot": str(path), "catalog": cat.name, "actuators": cat.names()})
    else:
        click.echo(str(path))


def _load_points(path: str) -> dict[str, np.ndarray]:

    try:
        data = json.loads(read_limited(path).decode("utf-8"))
    except FileNotFoundError:
        raise GlamdringError(f"{path}: file not found") from None
    except OSError as exc:
        raise GlamdringError(f"{path}: cannot read ({exc.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise GlamdringError(f"{path}: not a valid UTF-8 JSON file ({short(str(exc), 120)})") from None
    if not isinstance(data, dict):
        raise GlamdringError(f"{path}: expected an object {{joint type: [[qd, tau], ...], ...}} over the joint types "
                             f"{', '.join(default_layout().joint_types)}")
    try:
        return {k: act.as_points(v, what=f"{path}: {k}") for k, v in data.items()}
    except (TypeError, ValueError) as exc:
        raise GlamdringError(f"{path}: operating points must be lists of [qd, tau] numbers ({exc})") from None


@catalog.command("assign")
@click.argument("points_path", metavar="POINTS.json", type=click.Path(dir_okay=False))
@_CATALOG_OPTION
@click.option("--margin", default=act.DEFAULT_MARGIN, show_default=True, type=bounded("catalog assign --margin"),
              help="Safety margin on torque and speed (0.15 = 15 %).")
@_JSON_OPTION
@handle_errors
def assign_cmd(points_path: str, catalog_name: str, margin: float, as_json: bool) -> None:
    """Cheapest covering actuator per joint type for logged (|q̇| rad/s, |τ| N·m) points.

    POINTS.json: {"hip_roll": [[qd, tau], ...], "hip_pitch": [...], "knee": [...]}. Exit 0 either way; "ok" says
    whether every joint type got a motor.
    """
    if not (0.0 <= margin < 1.0):
        raise GlamdringError(f"--margin = {margin!r}: expected a number in [0, 1) (0.15 = 15 %)")
    result = act.assign(_load_points(points_path), act.load_catalog(catalog_name), margin,
                        joint_types=default_layout().joint_types)  # a points file names no robot: the default family
    out = {"ok": result.ok, "actuators": result.actuators, "coverage_ratio": result.ratios,
           "margin": margin, "messages": result.messages}
    if as_json:
        echo_json(out)
        return
    for joint, name in result.actuators.items():
        click.echo(f"{joint:10s} {name or '-':14s} demand/available {result.ratios[joint]:.2f}")
    for m in result.messages:
        click.echo(m)
