"""Check that today's code still computes the committed records, by replaying their start.

A run's first episodes do not depend on its budget: training a copy of a committed spec with
a short budget must give, bit for bit, the first rows of the committed ``curve.csv`` (less
its ``wall_time`` column) and the first rows of ``curriculum.json``'s ``history`` and
``bandit_steps``. This replays one record of every kind (its spec less the seed and the
training setting: :func:`rgsc.experiments.results.spec_kind`) in a store, a few seconds
each, where ``make bench-quick`` retrains the whole quick profile. The same code gives other
bits on another CPU (its matmul kernels sum in another order), so only records made on this
machine's CPU (``timings.json``'s ``machine``; ``--machine`` names another) are replayed;
where the store has none, the check says so and fails, since it compared nothing. The
result, record by record, is written to ``benchmarks/results/replay_records.json`` (or
``--out``); it names the NumPy kernels ``NPY_DISABLE_CPU_FEATURES`` switched off, if any.

    python benchmarks/replay_records.py                       # data/runs/paper, ~3 min
    python benchmarks/replay_records.py --reference data/runs/quick --per-kind 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks.quick_wallclock import csv_rows  # noqa: E402
from rgsc.experiments.results import spec_kind  # noqa: E402
from rgsc.experiments.runner import execute  # noqa: E402
from rgsc.experiments.spec import RunSpec  # noqa: E402
from rgsc.experiments.store import RunStore, read_record_text  # noqa: E402
from rgsc.files import atomic_write_text  # noqa: E402
from rgsc.machine import machine_label  # noqa: E402

#: The parts of ``curriculum.json`` whose leading rows a shorter run must reproduce.
CURRICULUM_ROWS = ("history", "bandit_steps")


def shortened(spec: RunSpec, episodes: int, steps: int) -> RunSpec:
    """``spec`` with a budget of at most ``steps`` env steps (a budget in steps) or
    ``episodes`` episodes, rounded up to whole bandit steps so no step is cut short."""
    if spec.budget_steps:
        return dataclasses.replace(spec, budget_steps=min(steps, spec.budget_steps))
    per_step = spec.curriculum.K * spec.curriculum.episodes_per_step
    if spec.method in ("rgsc", "td"):
        episodes = -(-episodes // per_step) * per_step
    return dataclasses.replace(spec, budget_episodes=min(episodes, spec.budget_episodes))


def _first_difference(rows: list, ref: list) -> int:
    """The index of the first of ``rows`` that ``ref`` does not hold at the same place."""
    return next(i for i, r in enumerate(rows) if i >= len(ref) or ref[i] != r)


def compare_prefix(new: Path, ref: Path) -> str:
    """``same`` when the short run ``new`` is the start of record ``ref``, else ``differs:
    <what>``."""
    bad = []
    new_curve, ref_curve = csv_rows(new / "curve.csv"), csv_rows(ref / "curve.csv")
    if new_curve is None or ref_curve is None or len(new_curve) < 2:
        bad.append("curve.csv (missing or empty)")
    elif new_curve[0] != ref_curve[0] or ref_curve[: len(new_curve)] != new_curve:
        bad.append(f"curve.csv (from row {_first_difference(new_curve, ref_curve)})")
    # A record with no curriculum (the learner check's SB3 runs) has only its curve to match.
    has_cur = (ref / "curriculum.json").exists() or (ref / "curriculum.json.gz").exists()
    new_cur = json.loads(read_record_text(new / "curriculum.json")) if has_cur else {}
    ref_cur = json.loads(read_record_text(ref / "curriculum.json")) if has_cur else {}
    for key in CURRICULUM_ROWS:
        rows, ref_rows = new_cur.get(key, []), ref_cur.get(key, [])
        if ref_rows[: len(rows)] != rows:
            row = _first_difference(rows, ref_rows) + 1  # rows count from 1, as the curve's do
            bad.append(f"curriculum.json {key} (from row {row})")
    return "same" if not bad else "differs: " + ", ".join(bad)


def made_here(store: RunStore, machine: str) -> list[RunSpec]:
    """The store's complete records made on ``machine``, in hash order."""
    specs = []
    for h in sorted(store.done_hashes()):
        d = store.root / h
        try:
            if json.loads((d / "timings.json").read_text()).get("machine") != machine:
                continue
            spec = RunSpec.from_json_dict(json.loads((d / "spec.json").read_text()))
        except (OSError, ValueError):
            continue
        if spec.hash == h:
            specs.append(spec)
    return specs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--reference",
        default=str(ROOT / "data" / "runs" / "paper"),
        help="the store whose records are replayed (default: data/runs/paper)",
    )
    ap.add_argument(
        "--machine",
        help="replay the records labelled so in timings.json (default: this machine's label); "
        "use it where you know which CPU made them, e.g. records older than the label's "
        "CPU generation",
    )
    ap.add_argument(
        "--out",
        default=str(ROOT / "benchmarks" / "results" / "replay_records.json"),
        help="where the result is written (default: benchmarks/results/replay_records.json)",
    )
    ap.add_argument("--per-kind", type=int, default=1, help="records replayed per kind")
    ap.add_argument("--episodes", type=int, default=12, help="the replay's episode budget")
    ap.add_argument("--steps", type=int, default=3000, help="its budget where runs count steps")
    args = ap.parse_args(argv)
    for name in ("per_kind", "episodes", "steps"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    ref = RunStore(args.reference)
    if not ref.root.is_dir():
        ap.error(f"no store at {args.reference!r}")
    here = machine_label()
    machine = args.machine or here
    chosen: dict[str, list[RunSpec]] = {}
    for spec in made_here(ref, machine):
        group = chosen.setdefault(spec_kind(spec), [])
        if len(group) < args.per_kind:
            group.append(spec)
    specs = [s for group in chosen.values() for s in group]
    if not specs:
        print(f"no complete record in {args.reference} was made on {machine}: nothing compared")
        return 2
    rows = []
    with tempfile.TemporaryDirectory(prefix="rgsc-replay-") as tmp:
        store = RunStore(tmp)
        for spec in specs:
            short = shortened(spec, args.episodes, args.steps)
            t0 = time.perf_counter()
            execute(short, store)
            row = {
                "verdict": compare_prefix(store.run_dir(short), ref.run_dir(spec)),
                "hash": spec.hash,
                "env": spec.env_id,
                "train": spec.train_label,
                "curriculum": spec.to_json_dict().get("curriculum", {}),
                "seconds": round(time.perf_counter() - t0, 1),
            }
            rows.append(row)
            print(
                f"{row['verdict']:<8} {spec.hash} {spec.env_id} {spec.train_label} "
                f"curriculum={json.dumps(row['curriculum'])} ({row['seconds']:.0f} s)",
                flush=True,
            )
    same = sum(r["verdict"] == "same" for r in rows)
    made = "" if machine == here else f" (records made on {machine})"
    # NumPy picks its vector kernels by instruction set, which can move the curriculum's last
    # bits (docs/decisions.md); a replay run with some switched off says so in its result.
    disabled = os.environ.get("NPY_DISABLE_CPU_FEATURES")
    made += f" with NumPy's {disabled} kernels off" if disabled else ""
    print(f"{same} of {len(rows)} records replayed the same on {here}{made}")
    result = {"replayed_on": here, "records_made_on": machine, "reference": args.reference,
              "numpy_disabled_cpu_features": disabled,
              "episodes": args.episodes, "steps": args.steps, "same": same,
              "replayed": len(rows), "records": rows}  # fmt: skip
    atomic_write_text(Path(args.out), json.dumps(result, indent=1) + "\n")
    return 1 if same < len(rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
