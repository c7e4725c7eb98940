"""What every experiment shares: options and results, spec helpers, sub-run directories, statistics and CSV."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from glamdring_core.api import RunOptions, prepare_run_dir
from glamdring_core.base.atomic_io import check_out_path, read_json, write_json, write_text
from glamdring_core.base.errors import FieldError, GlamdringError
from glamdring_core.experiments.paper import ABLATION_SPECS, FAIL_MARKS
from glamdring_core.extend import registry as plugins
from glamdring_core.pipeline.synthesis import Outcome, synthesize
from glamdring_core.spec.loader import Spec, bundled_spec, load_spec, spec_from_dict
from glamdring_core.spec.resolved import spec_to_toml_dict


@attrs.frozen
class ExperimentOptions:
    """What every experiment takes: the output directory, the budget preset, the number of seeds (0…N−1) and the
    run options of its syntheses."""

    out: Path = attrs.field(converter=Path)
    preset: str = "quick"
    seeds: int = 3
    k: int | None = None
    """Variants per setting (``--k``): the K of each sub-run; None → the preset's K."""
    backend: str = "mujoco"
    executor: str = "local"
    workers: int | None = None
    progress: bool = False
    log: Callable[[str], None] | None = attrs.field(default=None, eq=False, repr=False)

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds))

    def say(self, msg: str) -> None:
        if self.log is not None:
            self.log(msg)


@attrs.frozen
class ExperimentResult:
    """What an experiment wrote: its name, directory, the written files by kind, a one-line summary, the data."""

    name: str
    out: Path
    files: dict[str, Path]
    summary: str
    data: dict[str, Any] = attrs.field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": self.name, "out": str(self.out), "files": {k: str(v) for k, v in self.files.items()},
                "summary": self.summary}


def spec_key(name: str) -> str:
    """The sub-run directory name and table label of a spec: a bundled name as is, a file by its stem."""
    return Path(name).stem if name.endswith(".toml") else name


def experiment_spec(name: str, preset: str, seed: int, payload_fraction: float | None = None,
                    k: int | None = None, init: str | None = None) -> Spec:
    """A bundled spec (or a spec file ``*.toml``) with the experiment's preset and seed (and, for the payload
    test, a payload fraction of ``body.nominal_mass``; with ``k``, K variants; with ``init``, that
    ``[training] init``)."""
    path = Path(name) if name.endswith(".toml") else bundled_spec(name)
    if not path.exists():
        raise FieldError("<experiment>", "spec", name, "one of " + ", ".join(ABLATION_SPECS) + " or a spec .toml file",
                         "no such spec")
    data = spec_to_toml_dict(load_spec(path))
    data["training"]["preset"] = preset
    data["search"]["seed"] = int(seed)
    if payload_fraction is not None:
        data["task"].pop("payload", None)
        data["task"]["payload_fraction"] = float(payload_fraction)
    if k is not None:
        data["search"]["K"] = int(k)
    if init is not None:
        data["training"]["init"] = init
    return spec_from_dict(data, str(path))


def pct(fraction: float) -> int:
    return int(round(100 * fraction))


def executor_for(opts: ExperimentOptions):
    return plugins.registry("executor").get(opts.executor)(opts.workers)


def map_landing(opts: ExperimentOptions, fn: Callable[[Any], Any], items: Sequence[Any],
                land: Callable[[int, Any], None]) -> None:
    """``fn`` over ``items`` through the experiment's executor, whose workers need not see the driver's files;
    ``land(i, value)`` writes each result on the driver — as each arrives with an executor that ships results
    (Ray), so a crash keeps the finished ones; after all of them otherwise."""
    executor = executor_for(opts)
    if getattr(executor, "ships_results", False):
        executor.map(fn, list(items), on_result=land)
        return
    for i, value in enumerate(executor.map(fn, list(items))):
        land(i, value)


def claim_dir(out: Path, name: str) -> None:
    """Mark ``out`` as holding experiment ``name``; refuse a directory that holds another experiment's tables."""

    check_out_path(out)
    path = out / "experiment.json"
    if path.exists():
        other = read_json(path, {"type": "object", "required": ["experiment"]})["experiment"]
        if other != name:
            hint = f"; collect its designs with --include {out}" if name == "gaits" else ""
            raise GlamdringError(f"{out}: this directory holds the {other} experiment; write {name} into another "
                                 f"--out{hint}")
    else:
        out.mkdir(parents=True, exist_ok=True)
        write_json(path, {"experiment": name})


def run_synthesis(spec: Spec, out: Path, opts: ExperimentOptions) -> Outcome:
    """One synthesis sub-run (resumes whatever ``out`` already holds)."""

    prepare_run_dir(spec, RunOptions(backend=opts.backend, executor=opts.executor, workers=opts.workers, out=str(out)))
    opts.say(f"synthesis {out}")
    return synthesize(spec, out, backend=opts.backend, executor=opts.executor, workers=opts.workers,
                      progress=opts.progress, log=opts.log)


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std())


def pm(values: Sequence[float], digits: int = 3) -> str:
    m, s = mean_std(values)
    return f"{m:.{digits}f} ± {s:.{digits}f}"


def marks(checks: Iterable[str]) -> str:
    return "".join(sorted({FAIL_MARKS[c] for c in checks if c in FAIL_MARKS}, key="†‡§*".index))


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]], fields: Sequence[str]) -> Path:

    fh = io.StringIO(newline="")
    w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv_value(r.get(k)) for k in fields})
    write_text(path, fh.getvalue())
    return path


def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, (list, tuple)):
        return " ".join(f"{x:.4f}" if isinstance(x, float) else str(x) for x in v)
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return v


def header(name: str, opts: ExperimentOptions) -> str:
    return (f"_glamdring experiment {name}: preset `{opts.preset}`, seeds 0…{opts.seeds - 1}, backend "
            f"`{opts.backend}`; every number is in `{name}.json`/`{name}.csv`._\n")

def options_dict(opts: ExperimentOptions) -> dict[str, Any]:
    return {"preset": opts.preset, "seeds": opts.seeds, "k": opts.k, "backend": opts.backend, "executor": opts.executor,
            "workers": opts.workers}
