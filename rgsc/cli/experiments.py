"""The paper's experiments and their run store: ``rgsc run``, ``status``, ``export``, ``verify``."""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

from rgsc.checks import check_choice
from rgsc.cli.usage import UsageError, check_folder, input_check, positive_int

STORE_HELP = "$RGSC_RUNS if set, else the profile's committed records (data/runs/<profile>)"


def add_parsers(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("run", help="run an experiment of the paper (or 'all')")
    r.add_argument(
        "experiment",
        help="table1..table7, fig1, fig6, all, budgets (the study the budgets come from), or "
        "learner_check (rgsc's cart-pole DDPG against a peer and a noise change), or sb3 "
        "(Stable-Baselines3's SAC and PPO under RGSC, notebook 10)",
    )
    r.add_argument(
        "--dry-run", action="store_true", help="list the runs that would train; train nothing"
    )
    r.add_argument(
        "--results-dir",
        default="",
        help="sb3 only: where its records go (default data/results/<profile>/sb3_runs)",
    )
    r.add_argument(
        "--arm", default=None, help="learner_check only: one arm (rgsc_ou, sb3_ou, rgsc_gaussian)"
    )
    r.add_argument("--profile", default="paper", help="smoke, quick or paper")
    r.add_argument("--workers", type=positive_int, default=None)
    r.add_argument("--executor", default=None, help="local (default) or ray")
    r.add_argument(
        "--save-weights",
        action="store_true",
        help="keep each run's actor weights (always, for a profile that says so: paper)",
    )
    r.add_argument("--no-progress", action="store_true")
    r.set_defaults(handler=cmd_run)

    s = sub.add_parser(
        "status",
        help=f"done / total runs per experiment, hours spent and left; the store: {STORE_HELP}",
    )
    s.add_argument("--profile", default="paper")
    s.set_defaults(handler=cmd_status)

    e = sub.add_parser(
        "export", help=f"write tidy CSVs of the finished runs; the store: {STORE_HELP}"
    )
    e.add_argument("--profile", default="paper")
    e.add_argument("--out", type=Path, required=True)
    e.set_defaults(handler=cmd_export)

    v = sub.add_parser(
        "verify",
        help="check every record's files against the checksums in its completion marker; "
        f"lists each bad record, exit code 1 if any; the store: {STORE_HELP}",
    )
    where = v.add_mutually_exclusive_group()
    where.add_argument("--profile", default="paper")
    where.add_argument("--runs-dir", type=Path, help="a run store folder instead")
    v.set_defaults(handler=cmd_verify)


def _experiment_names(name: str) -> list[str]:
    from rgsc.experiments.profiles import EXPERIMENTS, get_experiment

    if name in ("all", "budgets", "learner_check"):
        return list(EXPERIMENTS) if name == "all" else []
    get_experiment(name)
    return [name]


def _cmd_run_sb3(args: argparse.Namespace) -> int:
    from rgsc.experiments import sb3_study as study

    with input_check():
        if args.results_dir:
            check_folder(Path(args.results_dir), "--results-dir")
        results = args.results_dir or None
        missing = study.missing_runs(args.profile, results)
        if args.dry_run:
            total = len(study.runs_of(args.profile))
            print(f"sb3 [{args.profile}]: {len(missing)} of {total} runs would train")
            for run in missing:
                print(f"  {run.task} {run.method} seed {run.seed} [{run.key}]")
            return 0
        trained, total = study.train_missing(args.profile, results, progress=not args.no_progress)
    print(f"sb3 [{args.profile}]: {trained} trained, {total - trained} reused, {total} total")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from rgsc.experiments.executors import EXECUTORS, run_sweep
    from rgsc.experiments.plan import all_specs, experiment_specs
    from rgsc.experiments.profiles import get_profile

    with input_check():
        get_profile(args.profile)
        if args.results_dir and args.experiment != "sb3":
            raise UsageError(f"--results-dir {args.results_dir!r} applies to sb3 only")
        if args.experiment == "sb3":
            if args.arm is not None:
                raise UsageError(f"--arm {args.arm!r} applies to learner_check only")
            return _cmd_run_sb3(args)
        names = _experiment_names(args.experiment)
        executor = args.executor or os.environ.get("RGSC_EXECUTOR", "local")
        check_choice("executor", executor, EXECUTORS)
        if executor == "ray" and importlib.util.find_spec("ray") is None:
            raise UsageError("executor 'ray' needs ray: pip install 'rgsc[ray]'")
        if args.arm is not None and args.experiment != "learner_check":
            raise UsageError(f"--arm {args.arm!r} applies to learner_check only")
        if args.experiment == "all":
            specs = all_specs(args.profile)
        elif args.experiment == "learner_check":
            from rgsc.experiments.plan import learner_check_specs

            specs = learner_check_specs(args.profile, args.arm)
        elif args.experiment == "budgets":
            from rgsc.experiments.plan import budget_specs

            specs = budget_specs(args.profile)
        else:
            specs = experiment_specs(names[0], args.profile)
    if args.dry_run:
        from rgsc.experiments.executors import run_label
        from rgsc.experiments.store import RunStore

        store = RunStore()
        unique = list({s.hash: s for s in specs}.values())
        todo = [s for s in unique if not store.is_done(s)]
        print(f"{args.experiment} [{args.profile}]: {len(todo)} of {len(unique)} runs would "
              f"train in {store.root}")  # fmt: skip
        for s in todo:
            print(f"  {run_label(s)}")
        return 0
    res = run_sweep(
        specs,
        executor=args.executor,
        workers=args.workers,
        save_weights=args.save_weights or get_profile(args.profile).save_weights,
        progress=not args.no_progress,
        desc=f"{args.experiment} [{args.profile}]",
    )
    print(
        f"{args.experiment} [{args.profile}]: {len(res.completed)} trained, {res.skipped} reused,"
        f" {len(res.failures)} failed, {res.total} total"
    )
    for f in res.failures:
        print(f"\nFAILED {f.spec.hash} {f.spec.canonical_json()}\n{f.error}\n{f.traceback}",
              file=sys.stderr)  # fmt: skip
    if res.interrupted:
        print("interrupted: finished runs are kept; rerun to continue", file=sys.stderr)
        return 130
    return 0 if res.ok else 1


def cmd_status(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.results import status_table
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    with input_check():
        get_profile(args.profile)
    store = RunStore(report_store(args.profile))  # what the reports read: committed records too
    print(f"run store: {store.root}")
    print(status_table(args.profile, store).to_string(index=False))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.results import export
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    with input_check():
        get_profile(args.profile)
    check_folder(args.out, "--out")
    for path in export(args.profile, args.out, RunStore(report_store(args.profile))):
        print(path)
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    if args.runs_dir is not None:
        if not args.runs_dir.is_dir():
            what = "is a file, not a folder" if args.runs_dir.exists() else "does not exist"
            raise UsageError(f"--runs-dir {str(args.runs_dir)!r} {what}")
        store = RunStore(args.runs_dir)
    else:
        with input_check():
            get_profile(args.profile)
        store = RunStore(report_store(args.profile))
    live = sys.stderr.isatty()

    def progress(i: int, n: int) -> None:
        # In place on a terminal; in a log, one line before the work.
        if live:
            print(f"\rverify: {i} of {n} runs checked in {store.root}", end="", file=sys.stderr,
                  flush=True)  # fmt: skip
        elif i == 0:
            print(f"verify: checking {n} runs in {store.root}", file=sys.stderr, flush=True)

    found = store.verify(progress)
    if live:
        print(file=sys.stderr)
    for h, problem in found.bad.items():
        print(f"bad record {h}: {problem}")
    for h, problem in found.unfinished.items():
        print(f"not finished {h}: {problem}")
    print(f"verify: {found.good} record(s) intact, {len(found.bad)} bad, "
          f"{len(found.unfinished)} run(s) not finished (not records yet: a sweep redoes them), "
          f"in {store.root}")  # fmt: skip
    return 0 if found.ok else 1
