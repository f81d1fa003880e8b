"""The run store: one directory per spec hash, atomic files, a checksummed completion marker.

Layout of ``<store>/<hash>/``::

    spec.json         the canonical spec (written first)
    curve.csv         learning curve: one row per training episode
    checkpoints.csv   tidy evaluation rows at checkpoints (when the spec asks for them)
    eval.csv          tidy evaluation rows of the final policy
    curriculum.json   the curriculum's history (probabilities at every bandit step)
    timings.json      wall-clock seconds: training, curriculum evaluations, final evaluation;
                      the process's CPU seconds; env steps; when the run started and finished
                      (UTC) and on which machine
    policy/           the actor weights + config JSON (optional)
    DONE              completion marker: JSON with the SHA-256 of every file above

A record file whose text is over :data:`COMPRESS_OVER` bytes when it is written (the
per-episode ``curve.csv`` and ``curriculum.json`` of a long cart-pole run, where every
episode is a few dozen steps) is stored gzip-compressed as ``<name>.gz`` instead. The
``load_*`` readers accept either form, so a caller never needs to know which one a run has.

Promises:

* Every file is written atomically: a temp file in the same directory, fsync, ``os.replace``.
  A crash leaves either the old file or the new one, never half of one.
* ``DONE`` is written last, so a run is finished once its marker is there: a run another
  process is still writing has none. :meth:`RunStore.done_hashes` (what reports read) lists
  the finished runs from their markers alone, without reading their files.
* A sweep reuses a run only when ``DONE`` exists *and* every checksum in it matches
  (:meth:`RunStore.is_done`). Anything else (no marker, a truncated file, a checksum
  mismatch, a spec that does not hash to its directory name) is a partial or corrupted run:
  it is reported with a warning and redone. :meth:`RunStore.verify` (``rgsc verify``) makes
  the same check of every record in the store.
* A run is claimed with an exclusive ``flock`` on ``<hash>.lock`` while it is being trained,
  so two sweeps on one store never train or write the same run at once.
"""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import hashlib
import io
import json
import os
import shutil
import warnings
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rgsc.experiments.spec import RunSpec
from rgsc.files import atomic_write_bytes, atomic_write_json, atomic_write_text, gzip_bytes, to_json
from rgsc.paths import runs_dir

MARKER = "DONE"

#: Record text longer than this many bytes is written gzip-compressed (``<name>.gz``).
#: Every quick record and nearly every paper record is far below it, so those stay plain text.
COMPRESS_OVER = 1 << 20


class StoreError(RuntimeError):
    """The store cannot be written (read-only, disk full, ...)."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class Verification:
    """What :meth:`RunStore.verify` found in the store at ``root``: how many records are
    intact, which are bad and why, and which runs are not finished (hash: reason)."""

    root: Path
    good: int = 0
    bad: dict[str, str] = field(default_factory=dict)
    unfinished: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No bad record (a run not finished is not a bad record)."""
        return not self.bad


class RunStore:
    """A folder of runs keyed by spec hash. Defaults to ``$RGSC_RUNS`` or ``runs/``."""

    def __init__(self, root: str | os.PathLike | None = None):
        self.root = Path(root) if root is not None else runs_dir()

    def run_dir(self, spec: RunSpec) -> Path:
        return self.root / spec.hash

    # -- state ----------------------------------------------------------------------------
    def is_done(self, spec: RunSpec, *, warn: bool = True) -> bool:
        """True when the run's marker exists and every recorded checksum matches: the check a
        sweep makes before it reuses a run (anything else is redone)."""
        d = self.run_dir(spec)
        problem = self._check(d, spec)
        if problem is None:
            return True
        if warn and problem != "missing":
            warnings.warn(f"run {spec.hash} is {problem}; it will be redone", stacklevel=2)
        return False

    def _check(self, d: Path, spec: RunSpec | None = None, *, checksums: bool = True) -> str | None:
        """What is wrong with run folder ``d`` (None: nothing). ``checksums=False`` checks the
        marker, that every file it lists is there and the spec, but reads no other file."""
        if not d.exists():
            return "missing"
        marker = d / MARKER
        if not marker.exists():
            if (d / "FAILED.json").exists():
                return "a failed run (FAILED.json)"
            return "partial (no completion marker)"
        try:
            files = json.loads(marker.read_text())["files"]
        except (ValueError, KeyError, TypeError, OSError):
            return "corrupted (unreadable completion marker)"
        for name, digest in files.items():
            p = d / name
            if not p.is_file():
                return f"corrupted ({name} missing)"
            if checksums and _sha256(p) != digest:
                return f"corrupted ({name} does not match its checksum)"
        try:
            stored = RunSpec.from_json_dict(json.loads((d / "spec.json").read_text()))
        except (ValueError, OSError):
            return "corrupted (unreadable spec.json)"
        if stored.hash != d.name or (spec is not None and stored.hash != spec.hash):
            return "corrupted (spec.json does not hash to its directory)"
        return None

    def _run_dirs(self) -> list[Path]:
        """Every run folder (unrelated files and dot-folders are not runs), in name order."""
        if not self.root.exists():
            return []
        return sorted(d for d in self.root.iterdir() if d.is_dir() and not d.name.startswith("."))

    def done_hashes(self) -> set[str]:
        """Hashes of every finished run: its completion marker is readable, every file the
        marker lists is there and its spec hashes to its folder.

        The files' checksums are not read (that is :meth:`verify`, and :meth:`is_done` before
        a sweep reuses a run): the marker is written last, after every file, each of them
        atomically, so a run another process is still writing is never listed."""
        return {d.name for d in self._run_dirs() if self._check(d, checksums=False) is None}

    def verify(self, progress: Callable[[int, int], None] | None = None) -> Verification:
        """Check every record's checksums (as :meth:`is_done` does one run's).

        A folder with a completion marker is a record: it is ``bad`` when anything in it fails
        (a file missing or not matching its checksum, an unreadable marker or spec). A folder
        with none is a run not finished (being trained, failed, or left by a crash; a sweep
        redoes it): ``unfinished``, not bad. ``progress(i, n)`` is called before the first
        folder (``i = 0``) and after each one.
        """
        dirs = self._run_dirs()
        out = Verification(self.root)
        if progress is not None:
            progress(0, len(dirs))
        for i, d in enumerate(dirs, 1):
            # Looked at first: a run a sweep finishes meanwhile is not taken for a bad record.
            record = (d / MARKER).exists()
            problem = self._check(d)
            if problem is None:
                out.good += 1
            elif record:
                out.bad[d.name] = problem
            else:
                out.unfinished[d.name] = problem
            if progress is not None:
                progress(i, len(dirs))
        return out

    # -- claiming and writing ---------------------------------------------------------------
    def check_writable(self) -> None:
        """Raise :class:`StoreError` with a clear message unless the store can be written."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe = self.root / f".write-test.{os.getpid()}"  # per process: sweeps share stores
            atomic_write_bytes(probe, b"ok")
            os.unlink(probe)
        except OSError as e:
            raise StoreError(f"cannot write to run store {self.root}: {e.strerror}") from None

    @contextlib.contextmanager
    def claim(self, spec: RunSpec, *, blocking: bool = False) -> Iterator[bool]:
        """Exclusive claim on a run. Yields False when another process holds it."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.root / f".{spec.hash}.lock", os.O_CREAT | os.O_RDWR, 0o644)
        except OSError as e:
            raise StoreError(f"cannot write to run store {self.root}: {e.strerror}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
            except BlockingIOError:
                yield False
                return
            yield True
        finally:
            os.close(fd)  # closing releases the lock

    def begin(self, spec: RunSpec) -> Path:
        """Start (or restart) a run: clear any partial directory, write ``spec.json``."""
        d = self.run_dir(spec)
        try:
            if d.exists():
                # The marker goes first: a reader never takes a run being cleared for finished.
                (d / MARKER).unlink(missing_ok=True)
                shutil.rmtree(d)
            d.mkdir(parents=True)
            atomic_write_text(d / "spec.json", spec.canonical_json() + "\n")
        except OSError as e:
            raise StoreError(f"cannot write to run store {self.root}: {e.strerror}") from None
        return d

    def finish(self, spec: RunSpec) -> None:
        """Write the completion marker with the checksum of every file in the run."""
        d = self.run_dir(spec)
        files = {
            str(p.relative_to(d)): _sha256(p)
            for p in sorted(d.rglob("*"))
            if p.is_file() and p.name != MARKER and not p.name.startswith(".")
        }
        atomic_write_json(d / MARKER, {"hash": spec.hash, "files": files})

    def write_text(self, spec: RunSpec, name: str, text: str) -> Path:
        """Write one record file atomically, compressed when it is large (see the module
        docstring). Returns the path written."""
        return write_record_text(self.run_dir(spec) / name, text)

    def write_json(self, spec: RunSpec, name: str, obj: Any) -> Path:
        return self.write_text(spec, name, to_json(obj))

    # -- reading ----------------------------------------------------------------------------
    def has(self, spec: RunSpec, name: str) -> bool:
        """Whether the run holds record file ``name`` (in either form)."""
        return record_path(self.run_dir(spec) / name) is not None

    def read_text(self, spec: RunSpec, name: str) -> str:
        """The text of record file ``name``, whichever form it was stored in."""
        return read_record_text(self.run_dir(spec) / name)

    def load_csv(self, spec: RunSpec, name: str) -> pd.DataFrame:
        return pd.read_csv(io.StringIO(self.read_text(spec, name)))

    def load_eval(self, spec: RunSpec) -> pd.DataFrame:
        return self.load_csv(spec, "eval.csv")

    def load_curve(self, spec: RunSpec) -> pd.DataFrame:
        return self.load_csv(spec, "curve.csv")

    def load_json(self, spec: RunSpec, name: str) -> Any:
        return json.loads(self.read_text(spec, name))


class CachedRunStore(RunStore):
    """A run store as a report reads it: the finished runs are listed once, and each record
    file is read (and each CSV parsed) once, then served from memory.

    A report so sees one set of runs from its first table to its last, even while a sweep
    beside it finishes more (those show in the next report, or after :meth:`refresh`); a run
    being written is never in it (see :meth:`RunStore.done_hashes`). It writes as a
    :class:`RunStore` does, and forgets what it read when it begins or finishes a run;
    training in other processes (a sweep's workers) shows after :meth:`refresh`."""

    def __init__(self, root: str | os.PathLike | None = None):
        super().__init__(root)
        self.refresh()

    def refresh(self) -> None:
        """Forget the finished runs and the files read: the next read looks at the store."""
        self._done: frozenset[str] | None = None
        self._texts: dict[tuple[str, str], str] = {}
        self._frames: dict[tuple[str, str], pd.DataFrame] = {}
        self._derived: dict[Hashable, Any] = {}

    def done_hashes(self) -> set[str]:
        if self._done is None:
            self._done = frozenset(super().done_hashes())
        return set(self._done)

    def begin(self, spec: RunSpec) -> Path:
        self.refresh()
        return super().begin(spec)

    def finish(self, spec: RunSpec) -> None:
        super().finish(spec)
        self.refresh()

    def read_text(self, spec: RunSpec, name: str) -> str:
        key = (spec.hash, name)
        if key not in self._texts:
            self._texts[key] = super().read_text(spec, name)
        return self._texts[key]

    def load_csv(self, spec: RunSpec, name: str) -> pd.DataFrame:
        """A copy of the parsed frame (callers add columns to what they get)."""
        key = (spec.hash, name)
        if key not in self._frames:
            self._frames[key] = pd.read_csv(io.StringIO(super().read_text(spec, name)))
        return self._frames[key].copy()

    def memo(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """``make()``, once per ``key`` until the store forgets what it read: a value derived
        from the records that several of a report's tables or figures draw on. The value is
        shared, so a caller must not change it."""
        if key not in self._derived:
            self._derived[key] = make()
        return self._derived[key]


def write_record_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically, or gzip-compressed to ``<path>.gz`` when it is
    over :data:`COMPRESS_OVER` bytes. The gzip header carries no time stamp or file name, so
    the same text gives the same bytes (and the same checksum in ``DONE``)."""
    data = text.encode()
    path = Path(path)
    if len(data) > COMPRESS_OVER:
        path = path.with_name(f"{path.name}.gz")
        data = gzip_bytes(data)
    atomic_write_bytes(path, data)
    return path


def record_path(path: Path) -> Path | None:
    """Where record file ``path`` is stored: itself, ``<path>.gz``, or None when neither is."""
    path = Path(path)
    for p in (path, path.with_name(f"{path.name}.gz")):
        if p.is_file():
            return p
    return None


def read_record_text(path: Path) -> str:
    """The text of a record file written by :func:`write_record_text`, in either form."""
    found = record_path(path)
    if found is None:
        raise FileNotFoundError(f"no record file {path} (nor {Path(path).name}.gz)")
    if found != Path(path):  # the compressed form
        return gzip.decompress(found.read_bytes()).decode()
    return found.read_text()
