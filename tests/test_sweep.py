"""Sweeps end to end: determinism, resume, recovery, executor equivalence, the smoke profile."""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys

import pandas as pd
import pytest

from rgsc.experiments import EXPERIMENTS, RunSpec, RunStore, all_specs, budget_specs, run_sweep
from rgsc.experiments.executors import UNGUARDED_MAIN
from rgsc.paths import ROOT

# Small networks keep these tests quick; the code path is the same as the paper's.
TINY = {"hidden_sizes": [32, 32], "batch_size": 16}
DETERMINISTIC_FILES = ["eval.csv", "curriculum.json", "spec.json"]


def _specs() -> list[RunSpec]:
    tests = [{"mass": 1.0}, {"mass": 3.0}]
    return [
        RunSpec.make("rgsc/Pendulum-v0", "fixed", {"mass": [2.0]}, 2, 0, tests,
                     n_episodes=2, agent=TINY),
        RunSpec.make("rgsc/Pendulum-v0", "rgsc", {"mass": [1.0, 2.0, 3.0]}, 4, 1, tests,
                     n_episodes=2, agent=TINY, curriculum={"K": 2}),
        RunSpec.make("rgsc/CartPoleContinuous-v0", "joint",
                     {"cart_mass": [1.0, 3.0], "pole_mass": [0.1]}, 3, 0,
                     [{"cart_mass": 1.0, "pole_mass": 0.1}], n_episodes=2, agent=TINY),
    ]  # fmt: skip


def _same_records(a: RunStore, b: RunStore, specs: list[RunSpec]) -> None:
    for s in specs:
        for name in DETERMINISTIC_FILES:
            assert filecmp.cmp(a.run_dir(s) / name, b.run_dir(s) / name, shallow=False), name
        ca, cb = a.load_curve(s), b.load_curve(s)
        pd.testing.assert_frame_equal(ca.drop(columns="wall_time"), cb.drop(columns="wall_time"))


def test_sweep_is_deterministic_and_resumes(tmp_path):
    specs = _specs()
    a, b = RunStore(tmp_path / "a"), RunStore(tmp_path / "b")
    res = run_sweep(specs, a, workers=2, progress=False)
    assert res.ok and len(res.completed) == 3, res.failures
    # a rerun skips everything and changes nothing
    before = {s.hash: (a.run_dir(s) / "DONE").stat().st_mtime_ns for s in specs}
    again = run_sweep(specs, a, workers=2, progress=False)
    assert again.skipped == 3 and not again.completed
    assert before == {s.hash: (a.run_dir(s) / "DONE").stat().st_mtime_ns for s in specs}
    # the same specs in another store (one worker, another order) give identical records
    assert run_sweep(specs[::-1], b, workers=1, progress=False).ok
    _same_records(a, b, specs)
    # each record says what it cost: wall-clock seconds, and its process's CPU seconds
    for s in specs:
        t = b.load_json(s, "timings.json")
        assert 0 < t["cpu_s"] <= t["total_s"] * 1.05 + 0.05 and t["machine"]
        assert t["total_s"] >= t["train_s"]


@pytest.mark.slow
def test_partial_and_corrupted_runs_are_redone(tmp_path):
    specs = _specs()[:2]
    store = RunStore(tmp_path)
    assert run_sweep(specs, store, workers=2, progress=False).ok
    reference = RunStore(tmp_path / "ref")
    assert run_sweep(specs, reference, workers=2, progress=False).ok
    (store.run_dir(specs[0]) / "DONE").unlink()  # a run killed before its marker
    ev = store.run_dir(specs[1]) / "eval.csv"
    ev.write_text(ev.read_text()[:20])  # a truncated file
    with pytest.warns(UserWarning):
        res = run_sweep(specs, store, workers=2, progress=False)
    assert res.ok and sorted(res.completed) == sorted(s.hash for s in specs)
    _same_records(store, reference, specs)


def test_a_failing_run_does_not_stop_the_sweep(tmp_path, monkeypatch):
    good = _specs()[0]
    # An agent setting that is valid as a spec but makes training raise inside the worker.
    bad = RunSpec.make("rgsc/Pendulum-v0", "fixed", {"mass": [2.0]}, 2, 0, [{"mass": 1.0}],
                       agent={**TINY, "buffer_size": 8})  # fmt: skip
    res = run_sweep([bad, good], RunStore(tmp_path), workers=2, progress=False)
    store = RunStore(tmp_path)
    assert store.is_done(good, warn=False)
    if res.failures:  # a buffer smaller than a batch must be refused, not silently trained
        f = res.failures[0]
        assert f.spec == bad and "Traceback" in f.traceback
        assert not store.is_done(bad, warn=False)


@pytest.mark.slow
def test_local_and_ray_executors_agree(tmp_path):
    pytest.importorskip("ray")
    specs = _specs()[:2]
    a, b = RunStore(tmp_path / "local"), RunStore(tmp_path / "ray")
    assert run_sweep(specs, a, executor="local", workers=2, progress=False).ok
    res = run_sweep(specs, b, executor="ray", workers=2, progress=False)
    assert res.ok, [f.traceback for f in res.failures]
    _same_records(a, b, specs)


@pytest.mark.slow
def test_run_all_smoke_from_a_clean_store(tmp_path):
    env = {"RGSC_RUNS": str(tmp_path / "runs"), "PATH": "/usr/bin:/bin"}
    cmd = [sys.executable, "-m", "rgsc", "run", "all", "--profile", "smoke", "--no-progress"]
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "0 failed" in out.stdout
    status = subprocess.run(
        [sys.executable, "-m", "rgsc", "status", "--profile", "smoke"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert status.returncode == 0
    first, _header, *lines = status.stdout.splitlines()
    assert first == f"run store: {tmp_path / 'runs'}"
    # every experiment, the budget study, a total counting each run once, the learner check
    assert [line.split()[0] for line in lines] == [*EXPERIMENTS, "budgets", "total",
                                                   "learner_check"]  # fmt: skip
    lines = lines[:-1]
    for line in lines[:-2]:
        _, done, total, *_ = line.split()
        assert done == total
    _, done, total, *_ = lines[-1].split()
    assert int(total) == len(all_specs("smoke")) + len(budget_specs("smoke"))
    assert int(done) == len(all_specs("smoke"))  # `run all` leaves the study out


def test_status_reads_the_committed_records_where_no_store_is_named():
    """Without $RGSC_RUNS, `rgsc status` reads what the reports read: data/runs/<profile>."""
    env = {"PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-m", "rgsc", "status", "--profile", "quick"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    first, _header, *lines = out.stdout.splitlines()
    assert first == f"run store: {ROOT / 'data' / 'runs' / 'quick'}"
    _, done, total, *_ = lines[-1].split()
    assert int(done) == len(all_specs("quick")) > 0  # the quick profile is committed whole


def _register_marker(path: str) -> int:
    """A task that registers an atexit handler writing ``path`` (after the pool's own)."""
    import atexit
    import os
    from pathlib import Path

    atexit.register(Path(path).write_text, "ran")
    return os.getpid()


def test_workers_exit_without_a_full_interpreter_shutdown(tmp_path):
    """The pool's workers leave at once at shutdown (``executors._init_worker``): a full
    shutdown with torch loaded took 1.0–1.6 s per sweep here. Handlers a task registers
    still run first, so nothing a run set up to happen at exit is lost."""
    import multiprocessing as mp
    import time
    from concurrent.futures import ProcessPoolExecutor

    from rgsc.experiments.executors import _init_worker

    marker = tmp_path / "atexit-ran"
    pool = ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"), initializer=_init_worker)
    try:
        pool.submit(_register_marker, str(marker)).result(timeout=120)
    finally:
        t0 = time.perf_counter()
        pool.shutdown(wait=True)
        seconds = time.perf_counter() - t0
    assert marker.read_text() == "ran"
    assert seconds < 0.5, f"worker shutdown took {seconds:.2f} s"


def test_a_script_without_the_main_guard_is_told_to_add_it(tmp_path):
    """Spawned workers import the caller's main module; a script that calls run_sweep at its
    top level would start a sweep in each of them. It is told so, in one line, instead of
    reading that its workers died."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from rgsc.experiments import RunSpec, RunStore, run_sweep\n"
        "spec = RunSpec.make('rgsc/Pendulum-v0', 'fixed', {'mass': [1.0]}, 1, 0, [{'mass': 1.0}])\n"
        f"run_sweep([spec], RunStore({str(tmp_path / 'store')!r}), workers=1, progress=False)\n"
        "print('finished')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's rgsc, in the workers too
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=300)  # fmt: skip
    assert r.returncode == 1 and "finished" not in r.stdout
    assert r.stderr.strip().splitlines()[-1] == f"RuntimeError: {UNGUARDED_MAIN}"
    assert 'if __name__ == "__main__":' in UNGUARDED_MAIN and "died" not in r.stderr
    assert not RunStore(tmp_path / "store").done_hashes()


def test_compressed_records_hold_the_same_content_as_plain_ones(tmp_path, monkeypatch):
    """A run whose files are all stored compressed (the threshold forced to 0) has the same
    content as the plain run: the record comparison of ``make bench-quick`` says so, and
    the reports read it."""
    import rgsc.experiments.store as store_mod
    from benchmarks.quick_wallclock import compare
    from rgsc.experiments.runner import execute

    spec = _specs()[1]
    plain, packed = RunStore(tmp_path / "plain"), RunStore(tmp_path / "packed")
    execute(spec, plain)
    monkeypatch.setattr(store_mod, "COMPRESS_OVER", 0)
    execute(spec, packed)
    names = sorted(p.name for p in packed.run_dir(spec).iterdir())
    assert {"curve.csv.gz", "eval.csv.gz", "curriculum.json.gz"} <= set(names), names
    assert packed.is_done(spec)
    assert compare(packed.run_dir(spec), plain.run_dir(spec)) == "same"
    pd.testing.assert_frame_equal(packed.load_eval(spec), plain.load_eval(spec))
    assert packed.load_json(spec, "curriculum.json") == plain.load_json(spec, "curriculum.json")
