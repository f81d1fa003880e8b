"""Bad command-line input: the usage error (exit code 2) and the argument types that raise it."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NoReturn

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit code 2."""


@contextlib.contextmanager
def input_check() -> Iterator[None]:
    """Validation of user input: a ``ValueError`` raised inside is bad input (exit 2).

    Only these blocks map ``ValueError`` to a usage error; one raised later, during the
    work itself, is a bug and surfaces as one (a traceback, exit 1).
    """
    try:
        yield
    except ValueError as e:
        raise UsageError(str(e).splitlines()[0] if str(e) else type(e).__name__) from e


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, not argparse's usage block
        raise UsageError(message)


def parse_physics(items: list[str]) -> dict[str, float]:
    """``NAME=VALUE`` items as a dict of floats."""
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


def _int_at_least(low: int) -> Callable[[str], int]:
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


positive_int, nonneg_int = _int_at_least(1), _int_at_least(0)


def check_folder(path: Path, option: str) -> None:
    """A folder given on the command line: absent (it will be made), or a folder."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {str(path)!r} is a file, not a folder")
