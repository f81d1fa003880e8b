"""Measure the wall clock of the whole ``quick`` profile, from nothing.

Runs every ``quick`` run (``all_specs("quick")``, the runs ``rgsc run all --profile quick``
makes) with the default executor and 2 workers into a fresh, empty store, times it, and
compares each new record with the one in a reference store (the committed
``data/runs/quick``): ``eval.csv``, ``checkpoints.csv`` and ``curriculum.json`` byte for
byte, and ``curve.csv`` byte for byte once its ``wall_time`` column is dropped
(``timings.json`` and that column hold wall clocks). A record that differs means the code
no longer computes what the store holds, when both were made on the same CPU: the same code
gives other bits on another CPU (its matmul kernels sum in another order), so on a new
machine first make a reference there with the code in question (``--keep DIR`` from its
checkout), then compare with ``--reference DIR``. The output names both machines.
Writes ``benchmarks/results/quick_profile_wallclock.json``, which ``benchmarks.bench``
then quotes instead of its estimate.

    python benchmarks/quick_wallclock.py                  # 24–40 min on 2 cores here
    python benchmarks/quick_wallclock.py --experiment table1 --out FILE --keep DIR
"""

from __future__ import annotations

import argparse
import csv
import datetime
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks.bench.measure import loadavg  # noqa: E402
from rgsc.experiments.store import read_record_text  # noqa: E402
from rgsc.machine import machine_info, machine_label  # noqa: E402

COMPARED = ("eval.csv", "curve.csv", "checkpoints.csv", "curriculum.json")
#: Columns that hold wall clocks, dropped before comparing a CSV.
WALL_CLOCK_COLUMNS = ("wall_time",)


def csv_rows(path: Path) -> list[str] | None:
    """A record CSV's rows (plain or stored compressed) without its wall-clock columns, each
    row as one string; None when missing."""
    try:
        text = read_record_text(path)
    except FileNotFoundError:
        return None
    rows = list(csv.reader(io.StringIO(text)))
    keep = [i for i, name in enumerate(rows[0] if rows else []) if name not in WALL_CLOCK_COLUMNS]
    return [",".join(r[i] for i in keep) for r in rows]


def _content(path: Path) -> bytes | None:
    """A record file's text (plain or stored compressed), CSVs without their wall-clock
    columns; None when missing."""
    if path.suffix == ".csv":
        rows = csv_rows(path)
        return None if rows is None else "\n".join(rows).encode()
    try:
        return read_record_text(path).encode()
    except FileNotFoundError:
        return None


def compare(new_dir: Path, ref_dir: Path) -> str:
    """``same``, ``differs: <files>`` or ``no reference``."""
    if not (ref_dir / "DONE").exists():
        return "no reference"
    bad = [name for name in COMPARED if _content(new_dir / name) != _content(ref_dir / name)]
    return "same" if not bad else "differs: " + ", ".join(bad)


def reference_machines(ref: Path, hashes: list[str]) -> list[str]:
    """The machines that made the reference records (``unknown`` where a record predates
    ``timings.json``'s ``machine`` field)."""
    found = set()
    for h in hashes:
        try:
            found.add(json.loads((ref / h / "timings.json").read_text()).get("machine", "unknown"))
        except (OSError, json.JSONDecodeError):
            continue
    return sorted(found)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default=str(ROOT / "data" / "runs" / "quick"))
    ap.add_argument(
        "--out", default=str(ROOT / "benchmarks" / "results" / "quick_profile_wallclock.json")
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--experiment", default="all", help="all (the profile) or one, e.g. table1")
    ap.add_argument("--keep", default=None, help="an empty folder to keep the new store in")
    args = ap.parse_args(argv)

    from rgsc.experiments import RunStore, all_specs, experiment_specs, run_sweep

    if args.experiment == "all":
        specs = all_specs("quick")
    else:
        specs = experiment_specs(args.experiment, "quick")
    ref = Path(args.reference)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="rgsc-quick-") as tmp:
        if args.keep and Path(args.keep).exists() and any(Path(args.keep).iterdir()):
            raise SystemExit(f"--keep folder {args.keep!r} is not empty")
        store = RunStore(args.keep or tmp)
        load0, t0 = loadavg(), time.perf_counter()
        res = run_sweep(specs, store, executor="local", workers=args.workers, desc="quick runs")
        wall = time.perf_counter() - t0
        verdicts = {s.hash: compare(store.run_dir(s), ref / s.hash) for s in specs}
    counts: dict[str, int] = {}
    for v in verdicts.values():
        key = v if not v.startswith("differs") else "differs"
        counts[key] = counts.get(key, 0) + 1
    out = {
        "wall_s": wall,
        "runs": len(specs),
        "experiment": args.experiment,
        "ok": bool(res.ok),
        "failures": [str(f.error) for f in res.failures],
        "workers": args.workers,
        "executor": "local",
        "records_vs_reference": counts,
        "differing": {h: v for h, v in verdicts.items() if v.startswith("differs")},
        "reference": os.path.relpath(ref, ROOT),
        "reference_machines": reference_machines(ref, [s.hash for s in specs]),
        "machine": machine_label(),
        "commit": commit,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu": machine_info()["cpu"],
        "cores": machine_info()["cores"],
        "python": machine_info()["python"],
        "load_start": load0,
        "load_end": loadavg(),
    }
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_path = path.with_suffix(".json.tmp")
    tmp_path.write_text(json.dumps(out, indent=2) + "\n")
    os.replace(tmp_path, path)
    print(json.dumps({k: out[k] for k in ("wall_s", "runs", "ok", "records_vs_reference")}))
    return 0 if res.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
