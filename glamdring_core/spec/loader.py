"""Synthesis specification: the TOML schema and its validating loader (the frozen attrs classes of a spec live in
:mod:`glamdring_core.spec.model` and are re-exported here).

A spec file has the tables ``[task]``, ``[catalog]``, ``[search]``, ``[body]``, ``[robot]``, ``[controller]`` and
``[training]``
(all optional; every field has a documented default). Plugin names (``task.objective``, ``search.sampler``,
``controller.name``, ``robot.family``) are checked against the registered plugins, listing the available ones. Every problem — bad
TOML, unknown table or key (with a "did you mean"), wrong type, out-of-range value, inconsistent values, unknown
plugin — raises one :class:`SpecError` naming the file, the ``table.key``, the value and what is allowed. Nothing is
silently defaulted or coerced.

Example::

    [task]
    v_min = 0.3          # m/s
    v_max = 2.0          # m/s
    payload = 0.0        # kg (or payload_fraction = 0.5 of body.nominal_mass)
    p_max = 100.0        # W per actuator
    objective = "cot"    # speed | cot | payload | any registered objective (glamdring plugins)
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import attrs

from glamdring_core.base.errors import SpecError
from glamdring_core.base.inputs import read_limited, short
from glamdring_core.base.limits import MAX_LAYER_SIZE, MAX_LAYERS
from glamdring_core.env.gaits import INIT_GAITS
from glamdring_core.extend import registry as plugins
from glamdring_core.robot.family import family_for
from glamdring_core.sim.terrain import KINDS as TERRAIN_KINDS
from glamdring_core.spec.model import (
    BodySpec,
    CatalogSpec,
    ControllerSpec,
    RobotSpec,
    SearchSpec,
    Spec,
    TaskSpec,
    TrainingSpec,
)
from glamdring_core.spec.pipeline import PIPELINES, apply_pipeline, choose_pipeline
from glamdring_core.spec.presets import PRESETS, TrainingConfig
from glamdring_core.spec.resolved import spec_to_toml_dict

__all__ = ["BodySpec", "CatalogSpec", "ControllerSpec", "RobotSpec", "SearchSpec", "Spec", "TaskSpec", "TrainingSpec"]


# ------------------------------------------------------------------------------------------------------------------
# validation machinery
# ------------------------------------------------------------------------------------------------------------------


@attrs.frozen
class _Field:
    key: str
    attr: str
    kind: str  # "float" | "int" | "str" | "bool" | "strlist" | "masses"
    check: Callable[[Any], bool]
    allowed: str


def _num(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> Callable[[Any], bool]:
    def ok(v: Any) -> bool:
        return math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)

    return ok


_SCHEMA: dict[str, tuple[type, list[_Field]]] = {
    "task": (
        TaskSpec,
        [
            _Field("v_min", "v_min", "float", _num(0.0, 20.0), "a number in [0, 20] m/s"),
            _Field("v_max", "v_max", "float", _num(0.0, 20.0, lo_open=True), "a number in (0, 20] m/s"),
            _Field("payload", "payload", "float", _num(0.0, 200.0), "a number in [0, 200] kg"),
            _Field("payload_fraction", "payload_fraction", "float", _num(0.0, 5.0), "a number in [0, 5] (fraction of body.nominal_mass)"),
            _Field("p_max", "p_max", "float", _num(0.0, 10000.0, lo_open=True), "a number in (0, 10000] W per actuator"),
            _Field("objective", "objective", "str", lambda v: bool(v.strip()), "a registered objective name"),
            _Field("terrain", "terrain", "str", lambda v: v in TERRAIN_KINDS, "one of " + ", ".join(TERRAIN_KINDS)),
            _Field("terrain_rms", "terrain_rms", "float", _num(0.0, 0.2, lo_open=True), "a number in (0, 0.2] m"),
            _Field("terrain_wavelength", "terrain_wavelength", "float", _num(0.1, 10.0),
                   "a number in [0.1, 10] m"),
            _Field("terrain_slope", "terrain_slope", "float", _num(-20.0, 20.0), "a number in [-20, 20] degrees"),
            _Field("terrain_seed", "terrain_seed", "int", lambda v: 0 <= v < 2**32, "an integer in [0, 2^32)"),
            _Field("robustness", "robustness", "float", _num(0.0, 1.0),
                   "a fraction in [0, 1] of randomised episodes (0: off)"),
            _Field("max_cost_usd", "max_cost_usd", "float", _num(0.0, 1e7, lo_open=True),
                   "a number in (0, 1e7] USD (all 12 motors)"),
            _Field("engines", "engines", "strlist", lambda v: 1 <= len(v) == len(set(v)),
                   'a non-empty list of distinct registered simulators, e.g. ["mujoco", "pybullet"]'),
        ],
    ),
    "catalog": (
        CatalogSpec,
        [
            _Field("name", "name", "str", lambda v: bool(v.strip()), "a registered catalogue name or a path to a .toml file"),
            _Field("margin", "margin", "float", _num(0.0, 1.0, hi_open=True), "a number in [0, 1) (0.15 = 15 %)"),
            _Field("excursion_seconds", "excursion_seconds", "float", _num(0.0, 0.5),
                   "a number in [0, 0.5] s (0: every sample counts)"),
        ],
    ),
    "search": (
        SearchSpec,
        [
            _Field("K", "k", "int", lambda v: 1 <= v <= 1024, "an integer in [1, 1024]"),
            _Field("group_size", "group_size", "int", lambda v: 1 <= v <= 64, "an integer in [1, 64]"),
            _Field("seed", "seed", "int", lambda v: 0 <= v < 2**32, "an integer in [0, 2^32)"),
            _Field("sampler", "sampler", "str", lambda v: bool(v.strip()), "a registered sampler name (e.g. lhs)"),
            _Field("executor", "executor", "str", lambda v: bool(v.strip()), "a registered executor name (local, ray)"),
            _Field("ray_address", "ray_address", "str", lambda v: bool(v.strip()),
                   "auto, HOST:PORT or ray://HOST:PORT (the form is checked when the run is resolved)"),
            _Field("ray_cpus_per_task", "ray_cpus_per_task", "float", _num(0.0, 1024.0, lo_open=True),
                   "a number in (0, 1024] CPUs"),
            _Field("reselect", "reselect", "bool", lambda v: True, "true or false"),
            _Field("screen", "screen", "int", lambda v: 0 <= v <= 4096, "an integer in [0, 4096] bodies"),
            _Field("assignment", "assignment", "str", lambda v: v in ("objective", "cheapest"),
                   '"objective" or "cheapest"'),
            _Field("finalists", "finalists", "int", lambda v: 1 <= v <= 64, "an integer in [1, 64]"),
            _Field("replicas", "replicas", "int", lambda v: 1 <= v <= 8, "an integer in [1, 8]"),
            _Field("checkpoint", "checkpoint", "str", lambda v: v in ("variant", "group"), '"variant" or "group"'),
            _Field("reward", "reward", "str", lambda v: v in ("objective", "paper"), '"objective" or "paper"'),
            _Field("pipeline", "pipeline", "str", lambda v: v in PIPELINES, " or ".join(f'"{p}"' for p in PIPELINES)),
        ],
    ),
    "body": (
        BodySpec,
        [
            _Field("length", "length", "float", _num(0.1, 3.0), "a number in [0.1, 3] m"),
            _Field("width", "width", "float", _num(0.05, 2.0), "a number in [0.05, 2] m"),
            _Field("height", "height", "float", _num(0.02, 1.0), "a number in [0.02, 1] m"),
            _Field("mass", "mass", "float", _num(0.1, 500.0), "a number in [0.1, 500] kg"),
            _Field("nominal_mass", "nominal_mass", "float", _num(0.1, 1000.0), "a number in [0.1, 1000] kg"),
        ],
    ),
    "robot": (
        RobotSpec,
        [
            _Field("family", "family", "str", lambda v: bool(v.strip()), "a registered robot family (e.g. quadruped)"),
            _Field("path", "path", "str", lambda v: bool(v.strip()), "a URDF or MJCF file (or pybullet_data:<path>)"),
            _Field("thigh", "thigh", "str", lambda v: bool(v.strip()), "a glob pattern of the thigh links"),
            _Field("calf", "calf", "str", lambda v: bool(v.strip()), "a glob pattern of the calf links"),
            _Field("scale_min", "scale_min", "float", _num(0.1, 1.0), "a number in [0.1, 1] (fraction of the file's length)"),
            _Field("scale_max", "scale_max", "float", _num(1.0, 5.0), "a number in [1, 5] (fraction of the file's length)"),
            _Field("own_motor_mass", "own_motor_mass", "masses", lambda v: True,
                   "a table { hip_roll = kg, hip_pitch = kg, knee = kg }, each in (0, 20] kg"),
        ],
    ),
    "controller": (
        ControllerSpec,
        [
            _Field("name", "name", "str", lambda v: bool(v.strip()), "a registered controller name (e.g. hopf)"),
            _Field("init_gait", "init_gait", "str", lambda v: v in INIT_GAITS, "one of " + ", ".join(INIT_GAITS)),
        ],
    ),
    "training": (
        TrainingSpec,
        [
            _Field("preset", "preset", "str", lambda v: v in PRESETS, "one of " + ", ".join(PRESETS)),
            _Field("init", "init", "str", lambda v: bool(v.strip()),
                   '"prior", "scratch" or a path to a glamdring pretrain output'),
            _Field("randomize", "randomize", "bool", lambda v: True, "true or false"),
        ],
    ),
}

_TRAINING_FIELDS = {f.name: f for f in attrs.fields(TrainingConfig)}


def _suggest(key: str, options: list[str]) -> str:
    lowered = {o.lower(): o for o in options}
    if key.lower() in lowered:
        return f" (did you mean {lowered[key.lower()]!r}?)"
    close = difflib.get_close_matches(key, options, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _typed(file: str, field: str, value: Any, kind: str, allowed: str) -> Any:
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(file, field, value, allowed, "expected a number")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecError(file, field, value, allowed, "expected an integer")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SpecError(file, field, value, allowed, "expected a string")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SpecError(file, field, value, allowed, "expected true or false")
        return value
    if kind == "masses":
        joints = ("hip_roll", "hip_pitch", "knee")
        if not isinstance(value, dict) or set(value) != set(joints):
            raise SpecError(file, field, value, allowed, "expected a table with exactly the keys " + ", ".join(joints))
        for k in joints:
            v = value[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 0 < v <= 20):
                raise SpecError(file, f"{field}.{k}", v, "a number in (0, 20] kg", "out of range")
        return {k: float(value[k]) for k in joints}
    if kind == "strlist":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise SpecError(file, field, value, allowed, "expected a list of strings")
        return tuple(value)
    raise AssertionError(kind)


def _training_override(file: str, key: str, value: Any) -> Any:
    field = f"training.overrides.{key}"
    if key not in _TRAINING_FIELDS:
        raise SpecError(file, field, value, "one of " + ", ".join(_TRAINING_FIELDS),
                        "unknown training field" + _suggest(key, list(_TRAINING_FIELDS)))
    f = _TRAINING_FIELDS[key]
    default = f.default if f.default is not attrs.NOTHING else PRESETS["quick"].__getattribute__(key)
    if isinstance(default, tuple):
        sizes_ok = isinstance(value, list) and 1 <= len(value) <= MAX_LAYERS and all(
            isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_LAYER_SIZE for v in value)
        if not sizes_ok:
            raise SpecError(file, field, value, NET_ARCH_ALLOWED, "expected a list of layer sizes")
        return tuple(value)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SpecError(file, field, value, "true or false", "expected a boolean")
        return value
    if key in _CHOICES:
        allowed = " or ".join(repr(c) for c in _CHOICES[key])
        v = _typed(file, field, value, "str", allowed)
        if v not in _CHOICES[key]:
            raise SpecError(file, field, value, allowed, "unknown choice")
        return v
    if isinstance(default, int):
        lo_int, hi_int = INT_RANGES[key]
        text = f"an integer in [{lo_int}, {hi_int}]"
        v = _typed(file, field, value, "int", text)
        if not lo_int <= v <= hi_int:
            raise SpecError(file, field, value, text, "out of range")
        return v
    lo, hi, text = FLOAT_RANGES[key]
    v = _typed(file, field, value, "float", text)
    if not (math.isfinite(v) and lo <= v <= hi) or (lo == 0.0 and key not in _ZERO_OK and v == 0.0):
        raise SpecError(file, field, value, text, "out of range")
    return v


NET_ARCH_ALLOWED = f"a list of 1 to {MAX_LAYERS} integers in [1, {MAX_LAYER_SIZE}]"

#: Allowed range of every integer training override (inclusive). The upper ends bound one run's memory and time:
#: ≤ 256 envs per group (the presets use 8–64), ≤ 1e9 env-steps (the paper preset's 20M × 50), ≤ 1024 variants
#: (the sampler's limit, :data:`glamdring_core.builtin.samplers.MAX_K`).
INT_RANGES: dict[str, tuple[int, int]] = {
    "total_timesteps": (1, 10**9), "n_envs": (1, 256), "n_steps": (1, 8192), "batch_size": (1, 2**21),
    "n_epochs": (1, 100), "k": (1, 1024), "refine_timesteps": (1, 10**9), "select_every": (0, 100_000),
    "torch_threads": (1, 64), "screen": (0, 4096), "verify_episodes": (0, 1024),
}
#: Allowed range of every float training override: (lo, hi, allowed text). ``lo = 0`` is exclusive unless the key is
#: in ``_ZERO_OK``. Time spans are capped at 600 s (an episode, an evaluation) and 60 s (settling); the physics step
#: lies in [0.1, 50] ms and the control period in [0.1, 100] ms, so no override can make one rollout step count
#: explode (``eval_seconds = 1e300`` or ``physics_dt = 1e-300`` would run forever).
FLOAT_RANGES: dict[str, tuple[float, float, str]] = {
    "learning_rate": (0.0, 1.0, "a number in (0, 1]"),
    "gamma": (0.0, 1.0, "a number in (0, 1]"),
    "gae_lambda": (0.0, 1.0, "a number in (0, 1]"),
    "clip_range": (0.0, 1.0, "a number in (0, 1]"),
    "ent_coef": (0.0, 1.0, "a number in [0, 1]"),
    "log_std_init": (-5.0, 1.0, "a number in [-5, 1]"),
    "log_std_final": (-5.0, 1.0, "a number in [-5, 1]"),
    "episode_seconds": (0.0, 600.0, "a number in (0, 600] s"),
    "eval_seconds": (0.0, 600.0, "a number in (0, 600] s"),
    "settle_seconds": (0.0, 60.0, "a number in (0, 60] s"),
    "physics_dt": (1e-4, 0.05, "a number in [0.0001, 0.05] s"),
    "control_dt": (1e-4, 0.1, "a number in [0.0001, 0.1] s"),
    "max_grad_norm": (0.0, 100.0, "a number in (0, 100]"),
    "desired_kl": (0.0, 1.0, "a number in (0, 1]"),
    "select_after": (0.0, 1.0, "a fraction of training in [0, 1]"),
    "anneal_after": (0.0, 1.0, "a fraction of training in [0, 1]"),
    "lr_final_fraction": (0.0, 1.0, "a fraction of learning_rate in (0, 1]"),
}
_ZERO_OK = {"ent_coef", "select_after", "anneal_after"}
#: String training overrides and their allowed values.
_CHOICES = {"action_mode": ("increment", "target"), "refine_schedule": ("auto", "continue", "restart")}


#: Most physics steps per control step (control_dt / physics_dt); the presets use 2.
MAX_SUBSTEPS = 100

#: Training fields that set a run's *budget*: a ``--preset`` given on the command line replaces the spec's
#: overrides of these (so ``--preset smoke`` is always a smoke-sized run); every other override is kept.
BUDGET_FIELDS = ("total_timesteps", "refine_timesteps", "n_envs", "n_steps", "batch_size", "n_epochs", "k",
                 "episode_seconds", "eval_seconds", "settle_seconds")


def spec_from_dict(data: dict[str, Any], file: str = "<spec>", check_plugins: bool = True) -> Spec:
    """Validate a parsed TOML document and build a :class:`Spec`; raise :class:`SpecError` on the first problem.
    ``check_plugins=False`` skips looking the plugin names up in the registries."""
    if not isinstance(data, dict):
        raise SpecError(file, "<root>", data, "a TOML table", "expected a table")
    tables: dict[str, Any] = {}
    for table, content in data.items():
        if table not in _SCHEMA:
            raise SpecError(file, table, content, "tables " + ", ".join(_SCHEMA), "unknown table" + _suggest(table, list(_SCHEMA)))
        if not isinstance(content, dict):
            raise SpecError(file, table, content, "a TOML table [" + table + "]", "expected a table")
        cls, fields = _SCHEMA[table]
        by_key = {f.key: f for f in fields}
        kwargs: dict[str, Any] = {}
        for key, value in content.items():
            name = f"{table}.{key}"
            if table == "training" and key == "overrides":
                if not isinstance(value, dict):
                    raise SpecError(file, name, value, "a table of TrainingConfig fields", "expected a table")
                kwargs["overrides"] = {k: _training_override(file, k, v) for k, v in value.items()}
                continue
            if key not in by_key:
                options = list(by_key) + (["overrides"] if table == "training" else [])
                raise SpecError(file, name, value, "keys " + ", ".join(options), "unknown key" + _suggest(key, options))
            f = by_key[key]
            v = _typed(file, name, value, f.kind, f.allowed)
            if not f.check(v):
                raise SpecError(file, name, value, f.allowed, "out of range")
            kwargs[f.attr] = v
        tables[table] = kwargs
    apply_pipeline(file, tables)
    body = BodySpec(**tables.get("body", {}))
    task_kw = tables.get("task", {})
    task = TaskSpec(**task_kw, nominal_mass=body.nominal_mass)
    if task.payload is not None and task.payload_fraction is not None:
        raise SpecError(file, "task.payload_fraction", task.payload_fraction,
                        "either task.payload (kg) or task.payload_fraction, not both", "conflicting payload")
    if task.v_min > task.v_max:
        raise SpecError(file, "task.v_min", task.v_min, f"a number ≤ task.v_max = {task.v_max} m/s", "v_min > v_max")
    spec = Spec(
        task=task,
        catalog=CatalogSpec(**tables.get("catalog", {})),
        search=SearchSpec(**tables.get("search", {})),
        body=body,
        controller=ControllerSpec(**tables.get("controller", {})),
        training=TrainingSpec(**tables.get("training", {})),
        source=file,
        robot=RobotSpec(**tables.get("robot", {})),
    )
    _check_cross(spec)
    if check_plugins:
        _check_registered(spec)
    return spec


#: Spec fields that name a plugin: field → plugin kind.
PLUGIN_FIELDS = {"task.objective": "objective", "search.sampler": "sampler", "controller.name": "controller",
                 "robot.family": "robot"}


def _check_registered(spec: Spec) -> None:
    """Every plugin name in the spec is registered (else :class:`SpecError` listing the available names)."""

    values = {"task.objective": spec.task.objective, "search.sampler": spec.search.sampler,
              "controller.name": spec.controller.name, "robot.family": spec.robot.family}
    for field, kind in PLUGIN_FIELDS.items():
        names = plugins.registry(kind).names()
        if values[field] not in names:
            raise SpecError(spec.source, field, values[field], "one of " + ", ".join(names),
                            f"unknown {kind}" + _suggest(values[field], names))

    engines = plugins.registry("simulator").names()
    for engine in spec.task.engines:
        if engine not in engines:
            raise SpecError(spec.source, "task.engines", list(spec.task.engines),
                            "a list of registered simulators: " + ", ".join(engines),
                            f"unknown simulator {engine!r}" + _suggest(engine, engines))
    family_for(spec.robot, spec.source)  # a family that reads a robot file checks it here (SpecError)


def _check_cross(spec: Spec) -> None:
    file = spec.source
    k, g = spec.k, spec.search.group_size
    if g > k:
        raise SpecError(file, "search.group_size", g, f"an integer ≤ K = {k}", "group larger than K")
    if k % g:
        raise SpecError(file, "search.K", k, f"a multiple of search.group_size = {g}", "K not divisible by group_size")
    n = spec.screen
    if 0 < n < k:
        raise SpecError(file, "search.screen", n, f"0 or an integer ≥ K = {k}", "fewer screened bodies than variants")
    b = spec.body
    if b.width > b.length:
        raise SpecError(file, "body.width", b.width, f"a number ≤ body.length = {b.length} m", "trunk wider than long")
    if b.nominal_mass < b.mass:
        raise SpecError(file, "body.nominal_mass", b.nominal_mass, f"a number ≥ body.mass = {b.mass} kg", "nominal mass below trunk mass")
    try:
        tc = spec.training.resolve()
    except (TypeError, ValueError) as exc:  # pragma: no cover - overrides are validated field by field
        raise SpecError(file, "training.overrides", spec.training.overrides, "TrainingConfig fields", str(exc)) from None
    if spec.task.robustness and tc.verify_episodes == 0:
        raise SpecError(file, "training.overrides.verify_episodes", 0,
                        "an integer in [1, 1024] when task.robustness is set", "no randomised episodes to judge by")
    if tc.batch_size > tc.n_envs * tc.n_steps:
        raise SpecError(file, "training.overrides.batch_size", tc.batch_size,
                        f"an integer ≤ n_envs·n_steps = {tc.n_envs * tc.n_steps}", "minibatch larger than rollout")
    ratio = tc.control_dt / tc.physics_dt
    if abs(ratio - round(ratio)) > 1e-9 or not 1 <= round(ratio) <= MAX_SUBSTEPS:
        raise SpecError(file, "training.overrides.control_dt", tc.control_dt,
                        f"an integer multiple (1 to {MAX_SUBSTEPS}) of physics_dt = {tc.physics_dt} s",
                        "control period not a small multiple of the physics step")


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec TOML file; raise :class:`SpecError` naming the file, field and allowed values."""
    p = Path(path)
    file = str(path)
    try:
        raw = read_limited(p)
    except FileNotFoundError:
        raise SpecError(file, "<file>", file, "an existing spec TOML file", "file not found") from None
    except OSError as exc:
        raise SpecError(file, "<file>", file, "a readable spec TOML file", f"cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(file, "<file>", "<binary>", "a UTF-8 TOML file", "not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(file, "<toml>", short(str(exc), 120), "valid TOML", "TOML syntax error") from None
    except RecursionError:
        raise SpecError(file, "<toml>", "<nested>", "valid TOML of a few levels", "nested too deeply") from None
    return spec_from_dict(data, file)


def override(spec: Spec, *, objective: str | None = None, preset: str | None = None, seed: int | None = None,
             k: int | None = None, init: str | None = None, pipeline: str | None = None) -> Spec:
    """Apply command-line overrides (CLI beats spec), re-validated. ``preset`` also drops the spec's overrides of
    :data:`BUDGET_FIELDS` (see :func:`dropped_budget_overrides`), so a command-line preset fixes the budget."""
    data = spec_to_toml_dict(spec)
    if objective is not None:
        data.setdefault("task", {})["objective"] = objective
    if preset is not None:
        data.setdefault("training", {})["preset"] = preset
        kept = {k: v for k, v in data["training"].get("overrides", {}).items() if k not in BUDGET_FIELDS}
        if kept:
            data["training"]["overrides"] = kept
        else:
            data["training"].pop("overrides", None)
    if init is not None:
        data.setdefault("training", {})["init"] = init
    if seed is not None:
        data.setdefault("search", {})["seed"] = seed
    if k is not None:
        data.setdefault("search", {})["K"] = k
    if pipeline is not None:
        choose_pipeline(data, pipeline)
    return spec_from_dict(data, spec.source)


def dropped_budget_overrides(spec: Spec, preset: str | None) -> list[str]:
    """The spec's budget overrides that ``--preset`` replaces (for a note on the terminal)."""
    if preset is None:
        return []
    return sorted(k for k in spec.training.overrides if k in BUDGET_FIELDS)


def spec_from_resolved(data: Any, file: str) -> Spec:
    """Re-validate a resolved spec as :meth:`Spec.to_dict` wrote it (the ``spec`` of a ``result.json``) with the
    spec file's own ranges; plugin names are not looked up (a bundle made with a plugin not installed here still
    loads; using the plugin is what needs it). Raises :class:`SpecError` naming ``file``."""
    if not isinstance(data, dict):
        raise SpecError(file, "spec", data, "a resolved spec table", "expected a table")
    doc: dict[str, Any] = {}
    for table in _SCHEMA:
        content = data.get(table, {})
        if not isinstance(content, dict):
            raise SpecError(file, f"spec.{table}", content, "a table", "expected a table")
        doc[table] = dict(content)
    doc["task"] = {k: v for k, v in doc["task"].items() if k not in ("payload_mass", "nominal_mass") and v is not None}
    doc["search"] = {("K" if k == "k" else k): v for k, v in doc["search"].items() if v is not None and k != "K"} | (
        {"K": doc["search"]["K"]} if "K" in doc["search"] else {})
    training = {k: v for k, v in doc["training"].items() if v is not None}  # None = the field's "off" default
    preset = training.pop("preset", "quick")
    doc["training"] = {"preset": preset, **({"init": training.pop("init")} if "init" in training else {})}
    if training:
        doc["training"]["overrides"] = training
    return spec_from_dict(doc, file, check_plugins=False)


def bundled_spec(name: str = "default") -> Path:
    """Path of a spec shipped with the package (``default``, ``payload50``, ``power40w``)."""
    return Path(str(resources.files("glamdring_specs") / f"{name}.toml"))
