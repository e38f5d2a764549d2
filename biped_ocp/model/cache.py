"""An explicit store of built objects (compiled functions, integrators), keyed by content.

There is no module-level cache: whoever builds models owns a :class:`BuildCache` and passes it
on (``build_biped(..., cache=...)``); models built with the same cache share what is built, and
the keys are hashes of the serialized CasADi expressions plus the settings, so two models can
share an entry only when their compiled code is identical. Nothing leaks between caches.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Hashable
from typing import Any

import casadi as ca


def expression_key(*functions: ca.Function) -> str:
    """SHA-256 (24 hex digits) of the serialization of CasADi Functions."""
    h = hashlib.sha256()
    for fun in functions:
        h.update(fun.serialize().encode())
    return h.hexdigest()[:24]


class BuildCache:
    """Built objects keyed by content.

    Examples
    --------
    >>> cache = BuildCache()
    >>> cache.get_or_build(("answer",), lambda: 42)
    42
    >>> len(cache)
    1
    """

    def __init__(self) -> None:
        self._store: dict[Hashable, Any] = {}
        self.warnings: set[str] = set()
        #: Wall time spent generating and compiling C code for this cache's entries [s] (including
        #: waiting for another process compiling the same library); a run's difference of it is its
        #: compilation time, apart from its integration.
        self.compile_s = 0.0

    def get_or_build(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The object stored under ``key``, built by ``build()`` the first time."""
        if key not in self._store:
            self._store[key] = build()
        return self._store[key]

    def __contains__(self, key: Hashable) -> bool:
        return key in self._store

    def __len__(self) -> int:
        return len(self._store)

    def put(self, key: Hashable, value: Any) -> None:
        """Store ``value`` under ``key`` (replacing an entry)."""
        self._store[key] = value

    def warn_once(self, message: str) -> bool:
        """Emit a ``RuntimeWarning`` the first time ``message`` is seen by this cache; True if emitted."""
        import warnings

        if message in self.warnings:
            return False
        self.warnings.add(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)
        return True
