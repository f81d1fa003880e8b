"""``rgsc play`` (a saved policy's episode as a GIF or MP4) and ``rgsc runs`` (what to play)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rgsc.cli.usage import input_check, nonneg_int, parse_physics, positive_int


def add_parsers(sub: argparse._SubParsersAction) -> None:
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
    pl.add_argument("--seed", type=nonneg_int, help="with --table: the run's seed (default 0)")
    pl.add_argument("--physics", nargs="*", default=[], metavar="NAME=VALUE",
                    help="the test setting (default: the run's training setting)")  # fmt: skip
    pl.add_argument("--steps", type=positive_int, help="env steps (default the episode length)")
    pl.add_argument(
        "--episode",
        type=nonneg_int,
        default=0,
        help="start from the protocol's test start J (reset seed EVAL_SEED + J)",
    )
    pl.add_argument("--every", type=positive_int, default=1, help="keep every K-th frame")
    pl.add_argument("--width", type=nonneg_int, default=320, help="frame width, px (0: full)")
    pl.add_argument("--fps", type=float, help="frames per second (default: real time)")
    pl.add_argument("--out", type=Path, required=True, help="the .gif (or .mp4: needs ffmpeg)")
    pl.set_defaults(handler=cmd_play)
    ru = sub.add_parser("runs", help="list the runs there are to play (and which have a policy)")
    ru.add_argument("--profile", default="paper")
    ru.add_argument("--table", default=None, help="only this table's runs")
    ru.set_defaults(handler=cmd_runs)


def cmd_play(args: argparse.Namespace) -> int:
    import time

    from rgsc import play

    with input_check():
        job = play.prepare(
            args.run, out=args.out, table=args.table, profile=args.profile,
            train=play.parse_setting(args.train) if args.train else None, method=args.method,
            seed=args.seed, physics=parse_physics(args.physics), steps=args.steps,
            episode=args.episode, every=args.every, width=args.width, fps=args.fps,
        )  # fmt: skip
    t0 = time.perf_counter()
    path, rec = play.play(job)
    size = path.stat().st_size / 1e6
    print(play.describe(job, rec))
    print(f"wrote {path}: {len(rec.frames)} frames, {size:.2f} MB, "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    return 0


def cmd_runs(args: argparse.Namespace) -> int:
    from rgsc import play
    from rgsc.paths import report_store

    with input_check():
        table = play.list_runs(args.profile, args.table)
    print(f"run store: {report_store(args.profile)}")
    print(table.to_string(index=False))
    print(f"{int(table['policy'].sum())} of {len(table)} runs have a saved policy")
    return 0
