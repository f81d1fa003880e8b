"""``python -m benchmarks.bench``: run the sections, write ``bench_<size>.json`` and ``.md``."""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import importlib.util
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Any

from benchmarks.bench import sections
from benchmarks.bench.config import RESULT_TAG, SECTIONS, SIZES
from benchmarks.bench.measure import INLINE, json_default, loadavg, log
from benchmarks.bench.report import table_rows, to_markdown
from benchmarks.bench.tasks import TASKS
from rgsc.machine import cpu_flags, machine_info
from rgsc.paths import BENCH_RESULTS


def sb3_available() -> bool:
    if os.environ.get("RGSC_BENCH_NO_SB3"):
        return False
    return importlib.util.find_spec("stable_baselines3") is not None


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def bench_meta(sb3: bool) -> dict[str, Any]:
    """The machine (:mod:`rgsc.machine`), the libraries and the date of a bench."""
    machine = machine_info()
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu_model": machine["cpu"],
        "cores": machine["cores"],
        "cpu_flags_of_note": sorted(
            f for f in cpu_flags() if f.startswith(("amx", "avx512_bf16", "avx512f", "avx2"))
        ),
        "platform": platform.platform(),
        "python": machine["python"],
        "torch": _version("torch"),
        "stable_baselines3": _version("stable-baselines3") if sb3 else None,
        "numpy": _version("numpy"),
        "gymnasium": _version("gymnasium"),
        "rgsc": _version("rgsc"),
        "torch_threads_per_process": 1,
        "rgsc_update": _update_impl(),
    }


def _update_impl() -> str:
    """Which implementation of rgsc's DDPG update this process runs (the tasks inherit
    ``RGSC_NATIVE`` and the built library)."""
    from rgsc.agents import native

    where = "C++ (rgsc.agents.native)" if native.extension() else "Python (manual_grad)"
    return f"{where}, RGSC_NATIVE={native.mode()}"


def run_bench(size: str, repeats: int, out_dir: Path, names: list[str], sb3: bool):
    """Run the sections ``names`` at ``size``; write and return the results."""
    cfg = SIZES[size]
    INLINE["value"] = bool(cfg["inline"])
    t_start = time.perf_counter()
    res: dict[str, Any] = {
        "size": size,
        "repeats": repeats,
        "meta": bench_meta(sb3),
        "sb3": sb3,
        "params": cfg,
        "load_start": loadavg(),
        "sections": {},
        "section_loads": {},
        "section_wall_s": {},
    }
    import torch

    torch.set_num_threads(1)
    runners = {
        "train": lambda: sections.section_train(cfg, repeats, sb3),
        "sweep": lambda: sections.section_sweep(cfg, repeats),
        "success": lambda: sections.section_success(cfg, repeats, sb3),
        "eval": lambda: sections.section_eval(cfg, repeats),
        "curriculum": lambda: sections.section_curriculum(cfg, repeats),
        "quick": lambda: sections.section_quick(res["sections"], out_dir),
    }
    for name in SECTIONS:
        if name not in names:
            continue
        t0, la0 = time.perf_counter(), loadavg()
        res["sections"][name] = runners[name]()
        res["section_wall_s"][name] = time.perf_counter() - t0
        res["section_loads"][name] = {"start": la0, "end": loadavg()}
        log(f"{name}: done in {res['section_wall_s'][name]:.0f} s")
    res["load_end"] = loadavg()
    res["wall_s"] = time.perf_counter() - t_start
    res["targets"] = {
        k: res["sections"][k].get("pass")
        for k in ("train", "sweep", "eval", "curriculum")
        if k in res["sections"]
    }
    res["table"] = table_rows(res)
    out_dir.mkdir(parents=True, exist_ok=True)
    jf, mf = out_dir / f"bench_{size}.json", out_dir / f"bench_{size}.md"
    jf.write_text(json.dumps(_clean(res), indent=1, default=json_default, allow_nan=False) + "\n")
    md = to_markdown(res)
    mf.write_text(md)
    print(md)
    print(f"wrote {jf} and {mf}")
    return res


def _clean(o: Any) -> Any:
    """JSON without NaN/inf: a run that never reached success has ``null`` steps and time."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    return o


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--size", choices=sorted(SIZES), default="full")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per measurement (≥ 3)")
    ap.add_argument("--out", type=Path, default=BENCH_RESULTS, help="results folder")
    ap.add_argument("--sections", default=",".join(SECTIONS), help="comma-separated subset")
    ap.add_argument("--no-sb3", action="store_true", help="skip the SB3 parts")
    ap.add_argument("--render", action="store_true",
                    help="only rewrite bench_<size>.md from its JSON (no measuring)")  # fmt: skip
    ap.add_argument("--task", help=argparse.SUPPRESS)
    ap.add_argument("--params", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.task:  # a worker process: one measurement, result as a tagged JSON line
        import torch

        torch.set_num_threads(1)
        out = TASKS[args.task](json.loads(args.params))
        print(RESULT_TAG + json.dumps(out, default=json_default), flush=True)
        return 0
    if args.render:
        jf = args.out / f"bench_{args.size}.json"
        if not jf.is_file():
            ap.error(f"--render: no results file {jf}")
        (args.out / f"bench_{args.size}.md").write_text(to_markdown(json.loads(jf.read_text())))
        return 0
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    names = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = sorted(set(names) - set(SECTIONS))
    if unknown:
        ap.error(f"unknown sections {unknown} (known: {', '.join(SECTIONS)})")
    sb3 = sb3_available() and not args.no_sb3
    if not sb3:
        log("stable-baselines3 not available: its parts are skipped")
    run_bench(args.size, args.repeats, args.out, names, sb3)
    return 0
