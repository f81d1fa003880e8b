"""The ``rgsc`` command line (also ``python -m rgsc``).

    rgsc train --env rgsc/Pendulum-v0 --physics mass=1 --steps 30000 --seed 0 --out DIR
    rgsc run table1 --profile quick          # one experiment of the paper
    rgsc run all --profile smoke             # all of them
    rgsc run budgets --profile paper         # the budget study (docs/decisions.md)
    rgsc run learner_check --profile paper   # rgsc's DDPG against SB3's, and Gaussian noise
    rgsc run sb3 --profile quick             # the SB3 study (notebook 10): SAC and PPO under RGSC
    rgsc run all --profile paper --dry-run   # what would train, and nothing else
    rgsc status --profile quick              # done / total per experiment, time spent and left
    rgsc export --profile quick --out DIR    # tidy CSVs
    rgsc verify --profile paper              # every record's checksums (or --runs-dir DIR)
    rgsc report --profile quick              # every notebook, HTML report and RESULTS.md
    rgsc runs --table table1                 # the saved policies there are to play
    rgsc play RUN --physics mass=10 --steps 600 --out swing.gif   # watch one (or .mp4)
    rgsc play --table table1 --train mass=10 --seed 0 --physics mass=4 --out x.gif

Exit codes: 2 means bad input and nothing else (an unknown experiment, profile, notebook,
env, method or physics key, a negative or non-numeric value, a budget of 0, a bad
``RGSC_EXECUTOR``, an output path that is a file, a missing kernel or run store), reported
in one line on stderr before any work starts or anything in the store is touched. An error
during the work itself (a failing notebook, a full disk, a bug) is exit code 1, also one
line: ``rgsc: error: ...``. A sweep's failed runs are listed with their tracebacks.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

from rgsc.experiments.store import StoreError as StoreErrorType

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit code 2."""


@contextlib.contextmanager
def _input_check() -> Iterator[None]:
    """Validation of user input: a ``ValueError`` raised inside is bad input (exit 2).

    Only these blocks map ``ValueError`` to a usage error; one raised later, during the
    work itself, is a bug and surfaces as one (a traceback, exit 1).
    """
    try:
        yield
    except ValueError as e:
        raise UsageError(str(e).splitlines()[0] if str(e) else type(e).__name__) from e


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, not argparse's usage block
        raise UsageError(message)


def _parse_physics(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise UsageError(f"--physics expects NAME=VALUE, got {item!r}")
        try:
            out[name] = float(value)
        except ValueError:
            raise UsageError(f"physics value for {name!r} is not a number: {value!r}") from None
    return out


def _int_at_least(low: int):
    """An argparse type: an integer >= ``low``, with the bad text named in the error."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {text!r}")
        return v

    return parse


_positive_int, _nonneg_int = _int_at_least(1), _int_at_least(0)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rgsc", description="Reward-guided Stochastic Curriculum, reproduced.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    t = sub.add_parser("train", help="train one DDPG policy on one fixed setting")
    t.add_argument("--env", required=True, help="env id, e.g. rgsc/Pendulum-v0")
    t.add_argument("--physics", nargs="*", default=[], metavar="NAME=VALUE")
    t.add_argument("--steps", type=_positive_int, required=True, help="env steps (whole episodes)")
    t.add_argument("--seed", type=_nonneg_int, default=0)
    t.add_argument("--out", type=Path, required=True, help="folder for the policy and curve")
    t.add_argument(
        "--eval-every",
        type=_nonneg_int,
        default=2000,
        help="check the paper's success criterion every N env steps (0: never)",
    )
    t.add_argument(
        "--until-success",
        action="store_true",
        help="stop at the first check where the success criterion holds",
    )
    t.add_argument("--no-progress", action="store_true")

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
    r.add_argument("--workers", type=_positive_int, default=None)
    r.add_argument("--executor", default=None, help="local (default) or ray")
    r.add_argument(
        "--save-weights",
        action="store_true",
        help="keep each run's actor weights (always, for a profile that says so: paper)",
    )
    r.add_argument("--no-progress", action="store_true")

    store_help = "$RGSC_RUNS if set, else the profile's committed records (data/runs/<profile>)"
    s = sub.add_parser(
        "status",
        help=f"done / total runs per experiment, hours spent and left; the store: {store_help}",
    )
    s.add_argument("--profile", default="paper")

    e = sub.add_parser(
        "export", help=f"write tidy CSVs of the finished runs; the store: {store_help}"
    )
    e.add_argument("--profile", default="paper")
    e.add_argument("--out", type=Path, required=True)

    v = sub.add_parser(
        "verify",
        help="check every record's files against the checksums in its completion marker; "
        f"lists each bad record, exit code 1 if any; the store: {store_help}",
    )
    where = v.add_mutually_exclusive_group()
    where.add_argument("--profile", default="paper")
    where.add_argument("--runs-dir", type=Path, help="a run store folder instead")

    rp = sub.add_parser(
        "report", help="run the report notebooks: tables, figures, HTML reports, RESULTS.md"
    )
    _add_report_arguments(rp)
    _add_play_parsers(sub)
    return p


def _add_play_parsers(sub) -> None:
    """``rgsc play`` (a saved policy's episode as a GIF or MP4) and ``rgsc runs``."""
    pl = sub.add_parser("play", help="watch a saved policy: one episode as a GIF (or MP4)")
    pl.add_argument(
        "run",
        nargs="?",
        help="a run folder or hash (in $RGSC_RUNS, else data/runs/paper, data/runs/quick, "
        "runs/); or pick one with --table",
    )
    pl.add_argument("--table", help="table1..table7, fig1, fig6, ablation_k, budgets, ...")
    pl.add_argument("--profile", default="paper", help="with --table: smoke, quick or paper")
    pl.add_argument("--train", nargs="+", metavar="NAME=VALUE", help="with --table: the "
                    "training setting of a grid's run")  # fmt: skip
    pl.add_argument("--method", help="with --table: a method table's column (rgsc, joint, ...)")
    pl.add_argument("--seed", type=_nonneg_int, help="with --table: the run's seed (default 0)")
    pl.add_argument("--physics", nargs="*", default=[], metavar="NAME=VALUE",
                    help="the test setting (default: the run's training setting)")  # fmt: skip
    pl.add_argument("--steps", type=_positive_int, help="env steps (default the episode length)")
    pl.add_argument(
        "--episode",
        type=_nonneg_int,
        default=0,
        help="start from the protocol's test start J (reset seed EVAL_SEED + J)",
    )
    pl.add_argument("--every", type=_positive_int, default=1, help="keep every K-th frame")
    pl.add_argument("--width", type=_nonneg_int, default=320, help="frame width, px (0: full)")
    pl.add_argument("--fps", type=float, help="frames per second (default: real time)")
    pl.add_argument("--out", type=Path, required=True, help="the .gif (or .mp4: needs ffmpeg)")
    ru = sub.add_parser("runs", help="list the runs there are to play (and which have a policy)")
    ru.add_argument("--profile", default="paper")
    ru.add_argument("--table", default=None, help="only this table's runs")


def _cmd_play(args: argparse.Namespace) -> int:
    import time

    from rgsc import play

    with _input_check():
        job = play.prepare(
            args.run, out=args.out, table=args.table, profile=args.profile,
            train=play.parse_setting(args.train) if args.train else None, method=args.method,
            seed=args.seed, physics=_parse_physics(args.physics), steps=args.steps,
            episode=args.episode, every=args.every, width=args.width, fps=args.fps,
        )  # fmt: skip
    t0 = time.perf_counter()
    path, rec = play.play(job)
    size = path.stat().st_size / 1e6
    print(play.describe(job, rec))
    print(f"wrote {path}: {len(rec.frames)} frames, {size:.2f} MB, "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    return 0


def _cmd_runs(args: argparse.Namespace) -> int:
    from rgsc import play
    from rgsc.paths import report_store

    with _input_check():
        table = play.list_runs(args.profile, args.table)
    print(f"run store: {report_store(args.profile)}")
    print(table.to_string(index=False))
    print(f"{int(table['policy'].sum())} of {len(table)} runs have a saved policy")
    return 0


def _add_report_arguments(p: argparse.ArgumentParser) -> None:
    """``rgsc report``'s options: :class:`rgsc.reporting.pipeline.Config`'s fields."""
    p.add_argument("--profile", required=True, help="smoke, quick or paper")
    # Reports read the store and never train (`rgsc run` trains); the flag is the default,
    # kept so that older command lines still work.
    p.add_argument("--no-train", action="store_true", help=argparse.SUPPRESS)
    p.add_argument(
        "--runs-dir", default="", help="run store (default $RGSC_RUNS, else data/runs/<profile>)"
    )
    p.add_argument(
        "--results-dir", default="", help="default data/results/<profile>/ (smoke: build/smoke/)"
    )
    p.add_argument(
        "--figures-dir", default="", help="default figures/<profile>/ (smoke: build/smoke/)"
    )
    p.add_argument("--reports-dir", default="", help="default reports/<profile>/")
    p.add_argument("--executed-dir", default="", help="default build/notebooks/<profile>/")
    p.add_argument("--kernel", default="", help="Jupyter kernel (default: the manifest's, rgsc)")
    p.add_argument(
        "--only",
        nargs="*",
        default=[],
        metavar="NOTEBOOK",
        help="run only these notebooks (names or prefixes such as 01 05)",
    )
    p.add_argument("--log-output", action="store_true", help="stream the notebooks' output")


def _check_folder(path: Path, option: str) -> None:
    """A folder given on the command line: absent (it will be made), or a folder."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {str(path)!r} is a file, not a folder")


def _cmd_train(args: argparse.Namespace) -> int:
    import rgsc  # noqa: F401  (registers envs)
    from rgsc.envs import physics_keys

    _check_folder(args.out, "--out")
    with _input_check():
        keys = physics_keys(args.env)
        physics = _parse_physics(args.physics)
        for k, v in physics.items():
            if k not in keys:
                known = ", ".join(keys)
                raise UsageError(f"unknown physics key {k!r} for {args.env} (known: {known})")
            if not v > 0 or v == float("inf"):
                raise UsageError(f"physics value {k}={v!r} must be a finite positive number")
        import gymnasium as gym

        gym.make(args.env, **physics).close()  # the env's own checks, before any work
    from rgsc.training import train_single

    summary = train_single(
        args.env,
        physics,
        steps=args.steps,
        seed=args.seed,
        out=args.out,
        eval_every=args.eval_every,
        until_success=args.until_success,
        progress=not args.no_progress,
    )
    first = summary["first_success_step"]
    when = (
        f"first met at env step {first} ({summary['first_success_wall_s']:.0f} s)"
        if first
        else "not met"
    )
    print(f"success criterion on {summary['setting']}: {when}; saved to {args.out}")
    return 0


def _experiment_names(name: str) -> list[str]:
    from rgsc.experiments.profiles import EXPERIMENTS, get_experiment

    if name in ("all", "budgets", "learner_check"):
        return list(EXPERIMENTS) if name == "all" else []
    get_experiment(name)
    return [name]


def _cmd_run_sb3(args: argparse.Namespace) -> int:
    from rgsc.experiments import sb3_study as study

    with _input_check():
        if args.results_dir:
            _check_folder(Path(args.results_dir), "--results-dir")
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


def _cmd_run(args: argparse.Namespace) -> int:
    from rgsc.experiments.executors import EXECUTORS, run_sweep
    from rgsc.experiments.profiles import all_specs, experiment_specs, get_profile

    with _input_check():
        get_profile(args.profile)
        if args.results_dir and args.experiment != "sb3":
            raise UsageError(f"--results-dir {args.results_dir!r} applies to sb3 only")
        if args.experiment == "sb3":
            if args.arm is not None:
                raise UsageError(f"--arm {args.arm!r} applies to learner_check only")
            return _cmd_run_sb3(args)
        names = _experiment_names(args.experiment)
        executor = args.executor or os.environ.get("RGSC_EXECUTOR", "local")
        if executor not in EXECUTORS:
            raise UsageError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
        if executor == "ray" and importlib.util.find_spec("ray") is None:
            raise UsageError("executor 'ray' needs ray: pip install 'rgsc[ray]'")
        if args.arm is not None and args.experiment != "learner_check":
            raise UsageError(f"--arm {args.arm!r} applies to learner_check only")
        if args.experiment == "all":
            specs = all_specs(args.profile)
        elif args.experiment == "learner_check":
            from rgsc.experiments.profiles import learner_check_specs

            specs = learner_check_specs(args.profile, args.arm)
        elif args.experiment == "budgets":
            from rgsc.experiments.profiles import budget_specs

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


def _cmd_status(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.results import status_table
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    with _input_check():
        get_profile(args.profile)
    store = RunStore(report_store(args.profile))  # what the reports read: committed records too
    print(f"run store: {store.root}")
    print(status_table(args.profile, store).to_string(index=False))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.results import export
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    with _input_check():
        get_profile(args.profile)
    _check_folder(args.out, "--out")
    for path in export(args.profile, args.out, RunStore(report_store(args.profile))):
        print(path)
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from rgsc.experiments.profiles import get_profile
    from rgsc.experiments.store import RunStore
    from rgsc.paths import report_store

    if args.runs_dir is not None:
        if not args.runs_dir.is_dir():
            what = "is a file, not a folder" if args.runs_dir.exists() else "does not exist"
            raise UsageError(f"--runs-dir {str(args.runs_dir)!r} {what}")
        store = RunStore(args.runs_dir)
    else:
        with _input_check():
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


def _cmd_report(args: argparse.Namespace) -> int:
    from rgsc.reporting import pipeline

    names = ("runs_dir", "results_dir", "figures_dir", "reports_dir", "executed_dir")
    for name in names:
        if getattr(args, name):
            _check_folder(Path(getattr(args, name)), "--" + name.replace("_", "-"))
    cfg = pipeline.Config(
        args.profile,
        False,
        *(getattr(args, n) for n in names),
        kernel=args.kernel,
        only=list(args.only),
        log_output=args.log_output,
    )
    manifest = pipeline.load_manifest()
    with _input_check():
        pipeline.validate(cfg, manifest)
    try:
        pipeline.run_pipeline(cfg, manifest=manifest)
    except pipeline.NotebookFailed as e:  # the notebook, its cell and the error, in one line
        print(f"rgsc: error: {e}", file=sys.stderr)
        return 1
    return 0


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"rgsc: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    warnings.formatwarning = _one_line_warning  # e.g. "run ab12... is partial; it will be redone"
    try:
        with _input_check():
            args = build_parser().parse_args(argv)
        handler = {"train": _cmd_train, "run": _cmd_run, "status": _cmd_status,
                   "export": _cmd_export, "verify": _cmd_verify, "report": _cmd_report,
                   "play": _cmd_play, "runs": _cmd_runs}[args.command]  # fmt: skip
        return handler(args)
    except StoreErrorType as e:
        print(f"rgsc: error: {e}", file=sys.stderr)
        return 1
    except UsageError as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"rgsc: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("rgsc: interrupted", file=sys.stderr)
        return 130
    except OSError as e:  # includes StoreError's causes: a read-only or full disk
        print(f"rgsc: error: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - an error in the work itself: exit 1, not 2
        text = str(e).strip()
        first = f": {text.splitlines()[0]}" if text else ""
        print(f"rgsc: error: {type(e).__name__}{first}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
