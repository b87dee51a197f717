"""The machine a benchmark ran on, as its results record it."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def describe() -> dict:
    """Platform, CPU model and family/model numbers from /proc/cpuinfo
    (platform.processor() is empty on Linux), logical CPUs, Python."""
    cpu = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key in ("model name", "cpu family", "model", "cpu MHz") and key not in cpu:
                cpu[key] = value.strip()
            if key == "flags" and "flags" not in cpu:
                cpu["flags"] = " ".join(f for f in ("sse2", "avx", "avx2", "fma", "avx512f") if f in value.split())
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu": cpu.get("model name", platform.processor() or "unknown"),
        "cpu_family_model": f"{cpu.get('cpu family', '?')}/{cpu.get('model', '?')}",
        "cpu_mhz_reported": cpu.get("cpu MHz"),
        "simd": cpu.get("flags"),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
    }


if __name__ == "__main__":
    print(describe())
