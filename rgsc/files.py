"""Writing files safely: atomically, and with the same bytes for the same content.

Every file rgsc writes (run records, saved policies, reports, animations) goes through
:func:`atomic_write_bytes`: a temp file in the same folder, fsync, then ``os.replace``, so a
crash leaves either the old file or the new one, never half of one. :func:`to_json` and
:func:`gzip_bytes` give byte-stable forms, so the same content always has the same checksum.
"""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` (created if missing) for the block: one process
    at a time builds what several may want (a compiled library, a cached ceiling). The
    kernel releases it if the process dies."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file + fsync + rename), making its folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode())


def to_json(obj: Any) -> str:
    """The records' JSON form: sorted keys, one-space indent, NumPy scalars and arrays allowed."""
    return json.dumps(obj, indent=1, sort_keys=True, default=_json_default)


def atomic_write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` to ``path`` atomically, as :func:`to_json` gives it."""
    atomic_write_text(path, to_json(obj))


def _json_default(o: Any) -> Any:
    import numpy as np  # late: writing plain JSON needs no NumPy

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def gzip_bytes(data: bytes) -> bytes:
    """``data`` gzip-compressed with no time stamp or file name in the header: the same data
    gives the same bytes."""
    return gzip.compress(data, compresslevel=6, mtime=0)
