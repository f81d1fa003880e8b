"""The machine a process runs on, as every record and report names it."""

from __future__ import annotations

import os
import platform
from functools import cache
from pathlib import Path
from typing import Any


def _cpuinfo(field: str) -> str | None:
    """The first ``field : value`` of ``/proc/cpuinfo`` (Linux), else None."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith(field):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


@cache
def machine_info() -> dict[str, Any]:
    """The machine running this process: host name, CPU model, core count, OS, Python."""
    return {
        "node": platform.node(),
        "cpu": _cpuinfo("model name") or platform.processor() or platform.machine(),
        "cores": os.cpu_count() or 1,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
    }


def cpu_flags() -> set[str]:
    """The CPU's feature flags (``avx2``, ``avx512f``, ``amx_tile``, ...); empty off Linux."""
    return set((_cpuinfo("flags") or "").split())


def machine_label() -> str:
    m = machine_info()
    return f"{m['node']} ({m['cpu']}, {m['cores']} cores)"
