"""Values the reports compute from code alone, kept in ``build/cache``
(:func:`rgsc.paths.cache_dir`) so that one rebuild computes each once: the reference
controllers' ceilings, the curricula of a bandit with no preferred setting. Several notebooks
need each, in kernels of their own.

An entry's name hashes its key, the sources of the code it depends on, the numerical
libraries' versions and the CPU model (what its bits depend on: :func:`code_fingerprint`), so
a change to any of them is a new entry; nothing here is ever committed.

    path = entry("ceilings", key, CODE)
    value = computed_once(path, compute, write, read)
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

from rgsc.files import locked
from rgsc.machine import machine_info
from rgsc.paths import ROOT, cache_dir

T = TypeVar("T")


@lru_cache(maxsize=8)
def code_fingerprint(code: tuple[str, ...]) -> str:
    """A hash of the sources under ``code`` (paths from the repository root), the numerical
    libraries' versions and the CPU model."""
    h = hashlib.sha256()
    for part in code:
        path = ROOT / part
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            h.update(f.relative_to(ROOT).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    for lib in ("numpy", "pymunk", "gymnasium"):
        h.update(f"{lib}=={metadata.version(lib)}\0".encode())
    h.update(str(machine_info()["cpu"]).encode())
    return h.hexdigest()[:16]


def entry(kind: str, key: Any, code: Sequence[str], suffix: str = ".json") -> Path:
    """The cache file of ``key`` (JSON-serialisable) under ``<cache>/<kind>/``."""
    text = json.dumps([key, code_fingerprint(tuple(code))])
    return cache_dir() / kind / f"{hashlib.sha256(text.encode()).hexdigest()[:20]}{suffix}"


def computed_once(
    path: Path,
    compute: Callable[[], T],
    write: Callable[[Path, T], None],
    read: Callable[[Path], T],
) -> T:
    """``read(path)``, after ``write(path, compute())`` if no process has yet. One process
    computes while the others that want the same entry wait for its file: on a fresh clone
    two notebooks run at once, and some of these take seconds. ``write`` must be atomic."""
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        with locked(path.with_name(path.name + ".lock")):
            if not path.is_file():  # another process may have written it meanwhile
                write(path, compute())
    return read(path)
