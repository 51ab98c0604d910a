"""A small on-disk cache of JSON results keyed by content (used for the backstepping K design).

Entries live in ``$UMSCTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/umsctl``, else ``~/.cache/umsctl``,
one file per key, named by the SHA-256 of the key and written atomically. The cache is an
optimisation only: an unreadable, unwritable or corrupt entry is ignored (the result is then
computed), and ``UMSCTL_CACHE_DIR=""`` (empty) turns it off. Keys include
:data:`CACHE_VERSION`, so a change of the algorithms that fill it starts afresh.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from umsctl.atomic import atomic_write

#: Bumped whenever a cached algorithm changes its results.
CACHE_VERSION = "3"


def cache_dir() -> Path | None:
    """The cache folder, or None when caching is off."""
    explicit = os.environ.get("UMSCTL_CACHE_DIR")
    if explicit is not None:
        return Path(explicit) if explicit else None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "umsctl"


def _path(namespace: str, key: bytes) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    digest = hashlib.sha256(CACHE_VERSION.encode() + b"\0" + namespace.encode() + b"\0" + key).hexdigest()
    return folder / namespace / f"{digest}.json"


def load(namespace: str, key: bytes) -> dict | None:
    """The cached JSON object for ``key``, or None (missing, unreadable or corrupt)."""
    path = _path(namespace, key)
    if path is None:
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def store(namespace: str, key: bytes, value: dict) -> None:
    """Write ``value`` (JSON-serialisable) for ``key``; errors are ignored (caching is optional)."""
    path = _path(namespace, key)
    if path is None:
        return
    try:
        atomic_write(path, lambda f: json.dump(value, f))
    except OSError:
        pass
