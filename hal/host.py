"""The machine the code runs on, as benchmarks print it beside their figures: a shared
machine's timings hold for it alone, and the caches decide what a colour table costs."""

from __future__ import annotations

import os
import platform
from pathlib import Path

_CACHES = Path("/sys/devices/system/cpu/cpu0/cache")
_UNITS = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or what the platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def caches() -> list[tuple[str, int]]:
    """The first core's data and unified caches: ``("L1d", bytes)``, ``("L2", bytes)``, ...
    (empty where sysfs does not say)."""
    out = []
    for index in sorted(_CACHES.glob("index*")):
        try:
            level = (index / "level").read_text().strip()
            kind = (index / "type").read_text().strip()
            text = (index / "size").read_text().strip()
        except OSError:
            continue
        if kind == "Instruction":
            continue
        size = int(text.rstrip("KMG")) * _UNITS.get(text[-1:], 1)
        out.append((f"L{level}{'d' if kind == 'Data' else ''}", size))
    return out


def largest_cache_bytes(default: int = 64 << 20) -> int:
    """The largest cache's size, or ``default`` when it cannot be read."""
    return max((size for _, size in caches()), default=default)


def describe() -> str:
    """``"2 cores, <CPU>; caches L1d 48 KiB, L2 1280 KiB, ..."``."""
    listed = ", ".join(f"{name} {size >> 10} KiB" for name, size in caches())
    return f"{os.cpu_count()} cores, {cpu_name()}; caches {listed or 'unknown'}"
