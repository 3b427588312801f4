"""A registry of named entries contributed by the modules of one package (pure): the
control laws and the trajectories each keep one. A module of the package builds its
entry and calls :meth:`Registry.register` at import; the registry imports every module
of the package before it answers a question about its contents, the built-in ones
first, so every caller sees the same entries in the same order."""
from __future__ import annotations

import importlib
import pkgutil
from typing import Generic, TypeVar

from .validation import choice

T = TypeVar('T')


class Registry(Generic[T]):
    """Entries with a ``name``, registered by the modules of ``package``.

    ``kind`` is the parameter whose choices the names are (for the error that lists
    them); ``builtin`` the package's own entry modules in the order their entries are
    listed; ``not_entries`` the package's modules that register nothing (its base and
    helpers, never imported for discovery). Other modules found in the package are
    imported after the built-in ones, in name order, and listed after them.
    """

    def __init__(self, kind: str, package: str, builtin: tuple[str, ...],
                 not_entries: tuple[str, ...] = ('base',)) -> None:
        self.kind, self.package, self.builtin = kind, package, builtin
        self.not_entries = not_entries
        self._entries: dict[str, T] = {}
        self._loaded = False

    def register(self, entry: T) -> T:
        """Make ``entry`` known by its name; a second entry of the same name is refused."""
        name = entry.name  # type: ignore[attr-defined]
        known = self._entries.get(name)
        if known is not None and known is not entry:
            raise ValueError(f'{self.kind} {name!r} is registered already')
        self._entries[name] = entry
        return entry

    def registered(self) -> dict[str, T]:
        """The entries registered so far, in registration order (no discovery)."""
        return self._entries

    def names(self) -> tuple[str, ...]:
        """The names of every entry: built-in ones first, in ``builtin``'s order."""
        return tuple(self._ordered())

    def entries(self) -> tuple[T, ...]:
        """Every entry, in the order of :meth:`names`."""
        return tuple(self._ordered().values())

    def get(self, name: str) -> T:
        """The entry called ``name`` (ValueError listing the choices)."""
        self._load()
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            choice(self.kind, name, self.names())     # raises, naming the choices
            raise AssertionError(name)
        return entry

    def _load(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        path = importlib.import_module(self.package).__path__
        found = sorted(m.name for m in pkgutil.iter_modules(path)
                       if m.name not in self.not_entries)
        for module in (*self.builtin, *(m for m in found if m not in self.builtin)):
            importlib.import_module(f'{self.package}.{module}')

    def _rank(self, entry: T) -> int:
        module = type(entry).__module__.rpartition('.')[2]
        return self.builtin.index(module) if module in self.builtin else len(self.builtin)

    def _ordered(self) -> dict[str, T]:
        """The entries, the built-in modules' first in ``builtin``'s order (whatever
        order they were imported in), then the others in registration order."""
        self._load()
        return dict(sorted(self._entries.items(), key=lambda item: self._rank(item[1])))
