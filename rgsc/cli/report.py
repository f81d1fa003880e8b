"""``rgsc report``: the report notebooks, HTML reports and RESULTS.md."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rgsc.cli.usage import check_folder, input_check, positive_int


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """``rgsc report``'s options: :class:`rgsc.reporting.pipeline.Config`'s fields."""
    p = sub.add_parser(
        "report", help="run the report notebooks: tables, figures, HTML reports, RESULTS.md"
    )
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
    p.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        metavar="N",
        help="notebooks run at once (default: the CPU cores available, at most 4; "
        "1: one after another)",
    )
    p.add_argument("--log-output", action="store_true", help="stream the notebooks' output")
    p.set_defaults(handler=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    from rgsc.reporting import pipeline

    names = ("runs_dir", "results_dir", "figures_dir", "reports_dir", "executed_dir")
    for name in names:
        if getattr(args, name):
            check_folder(Path(getattr(args, name)), "--" + name.replace("_", "-"))
    cfg = pipeline.Config(
        args.profile,
        False,
        *(getattr(args, n) for n in names),
        kernel=args.kernel,
        only=list(args.only),
        log_output=args.log_output,
        jobs=args.jobs or pipeline.default_jobs(),
    )
    manifest = pipeline.load_manifest()
    with input_check():
        pipeline.validate(cfg, manifest)
    try:
        pipeline.run_pipeline(cfg, manifest=manifest)
    except pipeline.NotebookFailed as e:  # the notebook, its cell and the error, in one line
        print(f"rgsc: error: {e}", file=sys.stderr)
        return 1
    return 0
