"""How one measurement runs (a fresh interpreter, one torch thread) and how repeats are
summarised; the bench's log line."""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import time
from typing import Any

from benchmarks.bench.config import RESULT_TAG
from rgsc.paths import ROOT


def median(values: list[float]) -> float | None:
    """Median; ``inf`` counts as larger than everything (a run that never got there)."""
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return None
    m = statistics.median(vals)
    return None if math.isinf(m) else m


def summary(values: list[float], unit: str) -> dict[str, Any]:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return {
        "median": median(values),
        "values": [None if v is None or math.isinf(v) else v for v in values],
        "min": min(finite) if finite else None,
        "max": max(finite) if finite else None,
        "unit": unit,
    }


def ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


#: ``--size tiny`` runs the measurements in the bench's own process (no interpreter start-up
#: per measurement), so the test takes seconds; ``full`` gives each one a fresh process.
INLINE = {"value": False}


def run_task(task: str, params: dict[str, Any], timeout: float = 1800) -> dict[str, Any]:
    """Run one measurement in a fresh interpreter (one torch thread); return its JSON."""
    from benchmarks.bench.tasks import TASKS

    if INLINE["value"]:
        import torch

        torch.set_num_threads(1)
        torch.set_flush_denormal(False)  # the default a fresh process starts from
        return json.loads(json.dumps(TASKS[task](params), default=json_default))
    cmd = [sys.executable, "-m", "benchmarks.bench", "--task", task, "--params", json.dumps(params)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(RESULT_TAG):
            return json.loads(line[len(RESULT_TAG) :])
    tail = (proc.stderr or proc.stdout)[-3000:]
    raise RuntimeError(f"bench task {task} failed (rc {proc.returncode}):\n{tail}")


def loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def log(msg: str) -> None:
    la = loadavg()
    print(f"[bench {time.strftime('%H:%M:%S')} load {la}] {msg}", file=sys.stderr, flush=True)


def json_default(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
