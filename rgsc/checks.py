"""Validators for parameters given by a user: a config field, a spec value, a keyword.

Each returns the value in its checked form (a float, an int, the choice itself) or raises a
one-line ``ValueError`` that names the parameter and shows the bad value, so that a typo
says which field is wrong and what it held::

    check_positive("mass", -1.0)        # mass must be a finite positive number, got -1.0
    check_int("K", 0, at_least=1)       # K must be an integer >= 1, got 0
    check_fraction("eps", 2.0, low_open=True)  # eps must be in (0, 1], got 2.0
    check_choice("method", "rgs", ("fixed", "rgsc"))  # unknown method 'rgs' (known: fixed, rgsc)

A bool is never a number here, though Python counts ``True`` as 1: ``True`` where a mass or
a count belongs is a mistake. Neither is text: ``"1"`` is a typo in a config, not a mass.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Collection
from typing import Any, TypeVar

T = TypeVar("T")


def _real(name: str, value: Any, requirement: str, ok: Callable[[float], bool]) -> float:
    message = f"{name} must be {requirement}, got {value!r}"
    if isinstance(value, bool | str | bytes):
        raise ValueError(message)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(message) from None
    if not math.isfinite(v) or not ok(v):
        raise ValueError(message)
    return v


def check_finite(name: str, value: Any) -> float:
    """``value`` as a float when it is a finite number."""
    return _real(name, value, "a finite number", lambda v: True)


def check_positive(name: str, value: Any) -> float:
    """``value`` as a float when it is a finite number > 0."""
    return _real(name, value, "a finite positive number", lambda v: v > 0.0)


def check_nonnegative(name: str, value: Any) -> float:
    """``value`` as a float when it is a finite number >= 0."""
    return _real(name, value, "a finite number >= 0", lambda v: v >= 0.0)


def check_fraction(
    name: str, value: Any, *, low_open: bool = False, high_open: bool = False
) -> float:
    """``value`` as a float when it lies in [0, 1], or with ``low_open`` / ``high_open`` in
    the interval open at 0 / at 1."""
    interval = f"{'(' if low_open else '['}0, 1{')' if high_open else ']'}"

    def ok(v: float) -> bool:
        return (v > 0.0 if low_open else v >= 0.0) and (v < 1.0 if high_open else v <= 1.0)

    return _real(name, value, f"in {interval}", ok)


def check_int(name: str, value: Any, *, at_least: int, at_most: int | None = None) -> int:
    """``value`` as an int when it is an integer (a Python or NumPy one, not a bool) in
    ``at_least..at_most`` (no upper bound when ``at_most`` is None)."""
    # numbers.Integral covers NumPy's integers: an arm drawn by a Generator is an np.int64.
    whole = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not whole or value < at_least or (at_most is not None and value > at_most):
        bounds = f">= {at_least}" if at_most is None else f"in {at_least}..{at_most}"
        raise ValueError(f"{name} must be an integer {bounds}, got {value!r}")
    return int(value)


def check_choice(name: str, value: T, choices: Collection[Any]) -> T:
    """``value`` when it is one of ``choices`` (the keys, for a mapping)."""
    try:
        known = value in choices
    except TypeError:  # an unhashable value is no key of a mapping
        known = False
    if not known:
        raise ValueError(f"unknown {name} {value!r} (known: {', '.join(map(str, choices))})")
    return value
