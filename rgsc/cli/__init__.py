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

import sys
import warnings

from rgsc.cli import experiments, play, report, train
from rgsc.cli.usage import EXIT_USAGE, Parser, UsageError, input_check
from rgsc.experiments.store import StoreError as StoreErrorType


def build_parser() -> Parser:
    """The ``rgsc`` parser: each subcommand's parser sets ``handler``, the function it runs."""
    p = Parser(prog="rgsc", description="Reward-guided Stochastic Curriculum, reproduced.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in (train, experiments, report, play):
        group.add_parsers(sub)
    return p


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"rgsc: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    warnings.formatwarning = _one_line_warning  # e.g. "run ab12... is partial; it will be redone"
    try:
        with input_check():
            args = build_parser().parse_args(argv)
        return args.handler(args)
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
