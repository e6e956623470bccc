"""Discover grippers from installed plugins (entry-point group ``kinflow.grippers``)."""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
import os
import threading
import warnings
from pathlib import Path
from typing import Iterable

import pluggy

from ._errors import KinflowError, PluginWarning, RegistryError
from ._gripper_spec import GripperSpec
from ._hookspecs import GRIPPER_GROUP, PROJECT, GripperHooks

ENV_ALLOWLIST = "KINFLOW_PLUGINS"


@dataclasses.dataclass(frozen=True)
class Provider:
    """Where a gripper came from."""

    entry_point: str
    distribution: str
    version: str

    def __str__(self) -> str:
        return f"{self.distribution} {self.version} (entry point '{self.entry_point}')"


@dataclasses.dataclass(frozen=True)
class ProviderFailure:
    provider: Provider
    reason: str


def _provider(ep: md.EntryPoint) -> Provider:
    dist = getattr(ep, "dist", None)
    if dist is not None:
        return Provider(ep.name, dist.metadata["Name"], dist.version)
    return Provider(ep.name, ep.value.split(":")[0].split(".")[0], "unknown")


def _allowed(ep: md.EntryPoint, allow: set[str] | None) -> bool:
    if allow is None:
        return True
    prov = _provider(ep)
    return ep.name in allow or prov.distribution in allow


class GripperRegistry:
    """Grippers by name, loaded lazily from entry points.

    Args:
        entry_points: override discovery (tests); default: every installed ``kinflow.grippers``.
        allow: names of entry points or distributions to load; default: ``$KINFLOW_PLUGINS``
            (comma separated) when set, else all.
    """

    def __init__(self, entry_points: Iterable[md.EntryPoint] | None = None, allow: Iterable[str] | None = None):
        self._eps = None if entry_points is None else list(entry_points)
        if allow is None and os.environ.get(ENV_ALLOWLIST):
            allow = [s.strip() for s in os.environ[ENV_ALLOWLIST].split(",") if s.strip()]
        self._allow = None if allow is None else set(allow)
        self._specs: dict[str, GripperSpec] | None = None
        self._providers: dict[str, Provider] = {}
        self._failures: list[ProviderFailure] = []
        self._lock = threading.Lock()

    # ----------------------------------------------------------------- loading
    def _entry_points(self) -> list[md.EntryPoint]:
        if self._eps is not None:
            return self._eps
        return sorted(md.entry_points(group=GRIPPER_GROUP), key=lambda e: e.name)

    def _fail(self, prov: Provider, reason: str) -> None:
        self._failures.append(ProviderFailure(prov, reason))
        warnings.warn(f"kinflow: skipped gripper plugin {prov}: {reason}", PluginWarning, stacklevel=3)

    def _load(self) -> None:
        specs: dict[str, GripperSpec] = {}
        pm = pluggy.PluginManager(PROJECT)
        pm.add_hookspecs(GripperHooks)
        for ep in self._entry_points():
            if not _allowed(ep, self._allow):
                continue
            prov = _provider(ep)
            try:
                plugin = ep.load()
                pm.register(plugin, name=f"{prov.distribution}:{ep.name}")
                impls = [i for i in pm.hook.kinflow_grippers.get_hookimpls() if i.plugin is plugin]
                if not impls:
                    raise KinflowError("it implements no 'kinflow_grippers' hook")
                result = []
                for impl in impls:
                    result.extend(impl.function() or [])
            except Exception as exc:  # a broken plugin must not take the others down
                msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                self._fail(prov, f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__)
                continue
            for item in result:
                try:
                    spec = item if isinstance(item, GripperSpec) else GripperSpec.from_file(Path(item))
                except Exception as exc:
                    self._fail(prov, f"invalid gripper spec: {exc}")
                    continue
                if spec.name in specs:
                    raise RegistryError(
                        f"gripper '{spec.name}' is provided twice: by {self._providers[spec.name]} and by {prov}; "
                        f"uninstall one or restrict plugins with {ENV_ALLOWLIST}"
                    )
                specs[spec.name] = spec
                self._providers[spec.name] = prov
        self._specs = specs

    def _ensure(self) -> dict[str, GripperSpec]:
        with self._lock:
            if self._specs is None:
                self._load()
            return self._specs

    def reload(self) -> None:
        with self._lock:
            self._specs = None
            self._providers = {}
            self._failures = []

    # ------------------------------------------------------------------- access
    def names(self) -> list[str]:
        return sorted(self._ensure())

    def get(self, name: str) -> GripperSpec:
        specs = self._ensure()
        if name not in specs:
            avail = ", ".join(sorted(specs)) or "none (is kinflow-grippers installed?)"
            raise RegistryError(f"unknown gripper '{name}'; available: {avail}")
        return specs[name]

    def all(self) -> list[GripperSpec]:
        specs = self._ensure()
        return [specs[n] for n in sorted(specs)]

    def provider(self, name: str) -> Provider:
        self.get(name)
        return self._providers[name]

    def failures(self) -> list[ProviderFailure]:
        self._ensure()
        return list(self._failures)

    def __contains__(self, name: str) -> bool:
        return name in self._ensure()

    def __len__(self) -> int:
        return len(self._ensure())


registry = GripperRegistry()
get = registry.get
names = registry.names
