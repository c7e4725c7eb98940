"""Actuator catalogue files: reading and validating catalogue TOML, looking catalogues up by registered name, and
the consistency check of their published figures.

Catalogues are TOML files (``catalogs/default.toml``) registered by plugins (``glamdring_register_catalogs``);
:func:`load_catalog_file` validates every field against :data:`glamdring_core.actuators.model.FIELD_RULES` and reports
the file, the field, the value and what is allowed. The file format is documented in ``docs/actuators.md``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import attrs

from glamdring_core.actuators.model import (
    FIELD_RULES,
    Actuator,
    Catalog,
    check_field,
    cross_check,
    did_you_mean,
)
from glamdring_core.base.errors import CatalogError, GlamdringError
from glamdring_core.base.inputs import read_limited
from glamdring_core.extend.registry import registry

#: Tolerance of the consistency check "V/Kt_joint predicts the datasheet no-load speed" (docs/actuator_sources.md: ~15 %). Not a
#: model parameter: it only flags catalogue entries whose figures disagree with each other.
NO_LOAD_CHECK_TOLERANCE = 0.15

#: Units of the default catalogue whose datasheet no-load speed disagrees with V/Kt_joint by more than the tolerance:
#: name → (bound on the relative error, reason). Documented in docs/actuators.md; a test keeps this list honest.
NO_LOAD_CHECK_EXCEPTIONS: dict[str, tuple[float, str]] = {
    "AK80-6": (0.20, "nominal Kt 0.091 N·m/A predicts +15.1 %; T-Motor's measured q-axis Kt of the same motor family "
                     "(0.115) is higher, i.e. the nominal figure understates the back-EMF constant"),
    "AK10-9": (0.30, "published Kt 0.16 N·m/A predicts −28 % at both 24 V and 48 V; the published no-load speeds imply "
                     "Kt ≈ 0.115 N·m/A (≈ 0.16/√2: the two figures use different current bases)"),
    "MX-106": (0.20, "bam-identified Kt 2.19 N·m/A predicts +16.3 % against ROBOTIS' 45 rpm at 12 V"),
}

_TOP_KEYS = ("catalog", "sources", "actuators")
_CATALOG_KEYS = ("name", "description")


def _toml_line(exc: tomllib.TOMLDecodeError) -> int | None:
    lineno = getattr(exc, "lineno", None)
    if lineno:
        return int(lineno)

    m = re.search(r"line (\d+)", str(exc))
    return int(m.group(1)) if m else None


def _read_text(path: Any) -> tuple[str, str]:
    """Return (display name, text) for a filesystem path or an ``importlib.resources`` Traversable."""
    display = str(path)
    try:
        if isinstance(path, (str, os.PathLike)):

            return display, read_limited(path).decode("utf-8")
        return display, path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CatalogError(display, "<file>", display, "an existing catalogue TOML file", "file not found") from None
    except OSError as exc:
        raise CatalogError(display, "<file>", display, "a readable UTF-8 TOML file",
                           f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise CatalogError(display, "<file>", "<binary>", "a readable UTF-8 TOML file", "not UTF-8 text") from None


def catalog_from_dict(data: Mapping[str, Any], file: str = "<catalog>", name: str | None = None) -> Catalog:
    """Validate a parsed catalogue document and build a :class:`Catalog`; raise :class:`CatalogError` on the first
    problem, naming ``file``, the field (``actuators[3].gear_ratio``), the value and what is allowed.

    :param name: catalogue name to use instead of ``[catalog].name`` (the registered name).
    """
    for key, value in data.items():
        if key not in _TOP_KEYS:
            raise CatalogError(file, key, value, "top-level keys " + ", ".join(_TOP_KEYS),
                               "unknown key" + did_you_mean(key, list(_TOP_KEYS)))
    meta = data.get("catalog", {})
    if not isinstance(meta, Mapping):
        raise CatalogError(file, "catalog", meta, "a table [catalog] with name, description", "expected a table")
    for key, value in meta.items():
        if key not in _CATALOG_KEYS:
            raise CatalogError(file, f"catalog.{key}", value, "keys " + ", ".join(_CATALOG_KEYS),
                               "unknown key" + did_you_mean(key, list(_CATALOG_KEYS)))
        if not isinstance(value, str):
            raise CatalogError(file, f"catalog.{key}", value, "a string", "expected a string")
    source_ids = data.get("sources")
    if source_ids is not None:
        if not isinstance(source_ids, Mapping) or not all(isinstance(v, str) for v in source_ids.values()):
            raise CatalogError(file, "sources", source_ids, "a table id = \"description or URL\"", "expected a table of strings")
    entries = data.get("actuators")
    if not isinstance(entries, list) or not entries:
        raise CatalogError(file, "actuators", entries, "a non-empty array of tables [[actuators]]",
                           "missing" if entries is None else "expected a non-empty array of tables")
    actuators: list[Actuator] = []
    first_index: dict[str, int] = {}
    for i, entry in enumerate(entries):
        actuators.append(_actuator_from_dict(entry, i, file, source_ids, first_index))
    cat_name = name or meta.get("name") or Path(file).stem
    return Catalog(cat_name, tuple(actuators), source=file, description=meta.get("description", ""))


def _actuator_from_dict(entry: Any, i: int, file: str, source_ids: Mapping[str, str] | None,
                        first_index: dict[str, int]) -> Actuator:
    base = f"actuators[{i}]"
    if not isinstance(entry, Mapping):
        raise CatalogError(file, base, entry, "a table of actuator fields", "expected a table")
    label = f" (actuator {entry['name']!r})" if isinstance(entry.get("name"), str) else ""
    for key, value in entry.items():
        if key not in FIELD_RULES:
            raise CatalogError(file, f"{base}.{key}", value, "keys " + ", ".join(FIELD_RULES),
                               "unknown key" + did_you_mean(key, list(FIELD_RULES)) + label)
    values: dict[str, Any] = {}
    for key, rule in FIELD_RULES.items():
        if key not in entry:
            if rule.required:
                raise CatalogError(file, f"{base}.{key}", None, rule.allowed, "missing required key" + label)
            continue
        v, problem = check_field(key, entry[key])
        if problem:
            raise CatalogError(file, f"{base}.{key}", entry[key], rule.allowed, problem + label)
        values[key] = v
    if values["name"] in first_index:
        j = first_index[values["name"]]
        raise CatalogError(file, f"{base}.name", values["name"], "a name not used by another actuator",
                           f"duplicate name (already used by actuators[{j}])")
    first_index[values["name"]] = i
    if source_ids is not None:
        for s in values["sources"]:
            if s not in source_ids and "://" not in s:
                raise CatalogError(file, f"{base}.sources", list(values["sources"]),
                                   "ids defined in [sources] (" + ", ".join(source_ids) + ") or URLs",
                                   f"unknown source id {s!r}" + did_you_mean(s, list(source_ids)) + label)
    bad = cross_check(values)
    if bad:
        raise CatalogError(file, f"{base}.{bad[0]}", values[bad[0]], bad[2], bad[1] + label)
    return Actuator(**values)


def load_catalog_file(path: Any, name: str | None = None) -> Catalog:
    """Load and validate a catalogue TOML file (a path or an ``importlib.resources`` Traversable).

    A TOML syntax error is a :class:`CatalogError` naming the file and line; a bad field names ``actuators[i].field``.
    """
    display, text = _read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = _toml_line(exc)
        where = f"line {line}" if line else "<toml>"
        raise CatalogError(display, where, None, "valid TOML", f"TOML syntax error: {exc}") from None
    except RecursionError:
        raise CatalogError(display, "<toml>", "<nested>", "valid TOML of a few levels", "nested too deeply") from None
    return catalog_from_dict(data, file=display, name=name)


def _is_path_like(name_or_path: Any) -> bool:
    if isinstance(name_or_path, os.PathLike):
        return True
    return isinstance(name_or_path, str) and (name_or_path.endswith(".toml") or os.sep in name_or_path)


def load_catalog(name_or_path: Any) -> Catalog:
    """A catalogue by registered name (``glamdring catalog list``) or by path to a ``.toml`` file.

    A registered source may be a path/Traversable to a TOML file or a ready :class:`Catalog`. An unknown name raises
    the registry's :class:`~glamdring_core.base.errors.UnknownPluginError` listing the registered catalogues.
    """
    if isinstance(name_or_path, Catalog):
        return name_or_path
    if _is_path_like(name_or_path):
        return load_catalog_file(name_or_path)

    source = registry("catalog").get(name_or_path)
    return _from_source(name_or_path, source)


def _from_source(name: str, source: Any) -> Catalog:
    if isinstance(source, Catalog):
        return source
    if isinstance(source, (str, os.PathLike)) or hasattr(source, "read_text"):
        return load_catalog_file(source, name=name)
    raise GlamdringError(f"catalogue {name!r} is registered as {source!r}: expected a TOML path or a Catalog")


def list_catalogs() -> dict[str, Catalog]:
    """Every registered catalogue, loaded: name → :class:`Catalog`."""

    return {entry.name: _from_source(entry.name, entry.obj) for entry in registry("catalog")}




def no_load_check(catalog: Catalog) -> list[dict[str, Any]]:
    """Per actuator: model no-load V/Kt_joint vs datasheet no-load speed (rad/s) and their relative error.

    ``independent`` is False where the datasheet figure or Kt was itself derived from the other (the check is then
    true by construction). ``ok`` applies :data:`NO_LOAD_CHECK_TOLERANCE` or the unit's listed exception bound.
    """
    rows = []
    for a in catalog:
        err = a.no_load_speed_model / a.no_load_speed - 1.0
        independent = "no_load_speed" not in a.derived or a.derived["no_load_speed"].startswith("unit conversion")
        independent = independent and "kt" not in a.derived
        bound = NO_LOAD_CHECK_EXCEPTIONS.get(a.name, (NO_LOAD_CHECK_TOLERANCE, ""))[0]
        rows.append({
            "actuator": a.name,
            "model": a.no_load_speed_model,
            "datasheet": a.no_load_speed,
            "rel_error": err,
            "independent": independent,
            "bound": bound,
            "ok": (not independent) or abs(err) <= bound,
        })
    return rows


def catalog_digest(name_or_path: str) -> str:
    """Hash of a catalogue's *content* (every actuator's every field), so editing a catalogue file referenced by
    path changes the fingerprint although its name did not."""


    cat = load_catalog(name_or_path)
    blob = json.dumps([attrs.asdict(a) for a in cat], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
