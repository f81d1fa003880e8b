"""``rgsc train``: one DDPG policy on one fixed setting."""

from __future__ import annotations

import argparse
from pathlib import Path

from rgsc.checks import check_positive
from rgsc.cli.usage import (
    UsageError,
    check_folder,
    input_check,
    nonneg_int,
    parse_physics,
    positive_int,
)


def add_parsers(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("train", help="train one DDPG policy on one fixed setting")
    t.add_argument("--env", required=True, help="env id, e.g. rgsc/Pendulum-v0")
    t.add_argument("--physics", nargs="*", default=[], metavar="NAME=VALUE")
    t.add_argument("--steps", type=positive_int, required=True, help="env steps (whole episodes)")
    t.add_argument("--seed", type=nonneg_int, default=0)
    t.add_argument("--out", type=Path, required=True, help="folder for the policy and curve")
    t.add_argument(
        "--eval-every",
        type=nonneg_int,
        default=2000,
        help="check the paper's success criterion every N env steps (0: never)",
    )
    t.add_argument(
        "--until-success",
        action="store_true",
        help="stop at the first check where the success criterion holds",
    )
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(handler=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    import rgsc  # noqa: F401  (registers envs)
    from rgsc.envs import physics_keys

    check_folder(args.out, "--out")
    with input_check():
        keys = physics_keys(args.env)
        physics = parse_physics(args.physics)
        for k, v in physics.items():
            if k not in keys:
                known = ", ".join(keys)
                raise UsageError(f"unknown physics key {k!r} for {args.env} (known: {known})")
            check_positive(f"physics value {k}", v)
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
