"""The machine a process runs on, as every record and report names it."""

from __future__ import annotations

import os
import platform
import re
from functools import cache
from pathlib import Path
from typing import Any

CPUINFO = Path("/proc/cpuinfo")
#: How a label names the CPU's generation: ``/proc/cpuinfo``'s ``cpu family`` and ``model``.
GENERATION = "family {family} model {model}"
_GENERATION_RE = re.compile(GENERATION.format(family=r"\S+", model=r"\S+"))


def _cpuinfo(field: str) -> str | None:
    """The value of the first ``field : value`` line of ``/proc/cpuinfo`` (Linux), else None."""
    try:
        for line in CPUINFO.read_text().splitlines():
            key, sep, value = line.partition(":")
            if sep and key.strip().lower() == field:
                return value.strip()
    except OSError:
        pass
    return None


def cpu_generation() -> str | None:
    """``family F model M`` of the CPU (Linux), else None. A virtual machine's model name can
    be as vague as "AMD EPYC", which covers CPU generations whose vector kernels round
    differently (a record made on one EPYC VM replays on another, AVX-512 one with its bandit
    probabilities 1 ulp apart), so the label names the generation too."""
    family, model = _cpuinfo("cpu family"), _cpuinfo("model")
    return GENERATION.format(family=family, model=model) if family and model else None


@cache
def machine_info() -> dict[str, Any]:
    """The machine running this process: host name, CPU model and generation, core count,
    OS, Python."""
    return {
        "node": platform.node(),
        "cpu": _cpuinfo("model name") or platform.processor() or platform.machine(),
        "cpu_generation": cpu_generation(),
        "cores": os.cpu_count() or 1,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
    }


def cpu_flags() -> set[str]:
    """The CPU's feature flags (``avx2``, ``avx512f``, ``amx_tile``, ...); empty off Linux."""
    return set((_cpuinfo("flags") or "").split())


def machine_label() -> str:
    """How records and reports name this machine: ``node (CPU, generation, N cores)``; the
    same bits are promised only between runs of one label. Records made before the label
    named the generation read ``node (CPU, N cores)``."""
    m = machine_info()
    cpu = ", ".join(x for x in (m["cpu"], m["cpu_generation"]) if x)
    return f"{m['node']} ({cpu}, {m['cores']} cores)"


def names_generation(label: str) -> bool:
    """Whether a machine label names the CPU's generation (labels made before it was
    recorded do not): the field before ``N cores`` in the label's parentheses."""
    fields = label.removesuffix(")").split(", ")
    return len(fields) >= 3 and _GENERATION_RE.fullmatch(fields[-2]) is not None
