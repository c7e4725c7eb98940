"""Plugin loading and the per-kind registries.

:func:`get_plugin_manager` builds a pluggy ``PluginManager`` over the ``glamdring`` entry-point group (built-ins
are registered there exactly like third-party packages), honours ``GLAMDRING_DISABLE_PLUGINS`` (a comma-separated
list of plugin names, i.e. entry-point names) and calls ``check_pending()`` so a misspelled hookimpl fails at once.

:func:`registries` calls every ``glamdring_register_*`` hook, one implementation at a time, so each registration
is attributed to the plugin that made it. A duplicate name within a kind is a :class:`DuplicatePluginError`
naming both plugins; an unknown name is an :class:`UnknownPluginError` listing the available ones.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from importlib import metadata
from typing import Any

import attrs
import pluggy

from glamdring_core.base.errors import DuplicatePluginError, PluginError, UnknownPluginError
from glamdring_core.extend import hookspecs

ENTRY_POINT_GROUP = "glamdring"
DISABLE_ENV = "GLAMDRING_DISABLE_PLUGINS"

#: plugin kind → hook name
KINDS: dict[str, str] = {
    "simulator": "glamdring_register_simulators",
    "controller": "glamdring_register_controllers",
    "painter": "glamdring_register_painters",
    "robot": "glamdring_register_robots",
    "sampler": "glamdring_register_samplers",
    "objective": "glamdring_register_objectives",
    "catalog": "glamdring_register_catalogs",
    "executor": "glamdring_register_executors",
}


@attrs.frozen
class Entry:
    """One registered object: its name, the object, and the plugin (entry-point name) that registered it."""

    name: str
    obj: Any
    plugin: str


class Registry:
    """Name → object for one plugin kind, with explicit errors for duplicates and unknown names."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry] = {}

    def add(self, name: str, obj: Any, plugin: str) -> None:
        """Register ``obj`` under ``name`` for ``plugin``; raise :class:`DuplicatePluginError` on a clash."""
        if not isinstance(name, str) or not name:
            raise PluginError(f"plugin {plugin!r} registered a {self.kind} with an invalid name {name!r}")
        if name in self._entries:
            raise DuplicatePluginError(self.kind, name, self._entries[name].plugin, plugin)
        self._entries[name] = Entry(name, obj, plugin)

    def get(self, name: str) -> Any:
        """The object registered as ``name``; raise :class:`UnknownPluginError` listing the available names."""
        try:
            return self._entries[name].obj
        except KeyError:
            raise UnknownPluginError(self.kind, name, self.names()) from None

    def entry(self, name: str) -> Entry:
        """The :class:`Entry` registered as ``name`` (same errors as :meth:`get`)."""
        self.get(name)
        return self._entries[name]

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries[n] for n in self.names())


def disabled_plugins() -> set[str]:
    """Plugin names listed in ``GLAMDRING_DISABLE_PLUGINS`` (comma-separated)."""
    raw = os.environ.get(DISABLE_ENV, "")
    return {p.strip() for p in raw.split(",") if p.strip()}


def get_plugin_manager(extra_plugins: dict[str, object] | None = None) -> pluggy.PluginManager:
    """A plugin manager with every entry-point plugin of the ``glamdring`` group loaded (minus disabled ones).

    :param extra_plugins: name → plugin object registered in addition (used by tests and embedding code).
    """
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    blocked = disabled_plugins()
    for name in blocked:
        pm.set_blocked(name)
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in blocked or pm.has_plugin(ep.name):
            continue
        try:
            plugin = ep.load()
        except Exception as exc:  # a broken third-party plugin must not look like our crash
            raise PluginError(f"plugin {ep.name!r} ({ep.value}) failed to load: {exc}") from exc
        pm.register(plugin, name=ep.name)
    for name, plugin in (extra_plugins or {}).items():
        if name not in blocked:
            pm.register(plugin, name=name)
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {exc.plugin!r} has an unknown hook: {exc}") from exc
    return pm


def collect(pm: pluggy.PluginManager) -> dict[str, Registry]:
    """Call every registration hook and return one :class:`Registry` per kind."""
    result: dict[str, Registry] = {}
    for kind, hook_name in KINDS.items():
        reg = Registry(kind)
        hook = getattr(pm.hook, hook_name)
        for impl in reversed(hook.get_hookimpls()):  # registration order = load order
            plugin_name = impl.plugin_name

            def register(name: str, obj: Any, _p: str = plugin_name, _r: Registry = reg) -> None:
                _r.add(name, obj, _p)

            impl.function(register=register)
        result[kind] = reg
    return result


_CACHE: dict[tuple[str, ...], dict[str, Registry]] = {}


def registries(refresh: bool = False) -> dict[str, Registry]:
    """The registries of all installed, enabled plugins (cached per value of ``GLAMDRING_DISABLE_PLUGINS``)."""
    key = tuple(sorted(disabled_plugins()))
    if refresh or key not in _CACHE:
        _CACHE[key] = collect(get_plugin_manager())
    return _CACHE[key]


def registry(kind: str) -> Registry:
    """The registry of one kind (``simulator``, ``controller``, ``painter``, ``robot``, ``sampler``, ``objective``,
    ``catalog``, ``executor``)."""
    if kind not in KINDS:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds: {', '.join(KINDS)}")
    return registries()[kind]


def plugin_versions() -> dict[str, str]:
    """Plugin name → version of the distribution that provides it."""
    out: dict[str, str] = {}
    for dist, ep_names in _dists_by_entry_point().items():
        for n in ep_names:
            out[n] = dist
    return out


def _dists_by_entry_point() -> dict[str, list[str]]:
    res: dict[str, list[str]] = {}
    for dist in metadata.distributions():
        names = [ep.name for ep in dist.entry_points if ep.group == ENTRY_POINT_GROUP]
        if names:
            res.setdefault(f"{dist.metadata['Name']} {dist.version}", []).extend(names)
    return res
