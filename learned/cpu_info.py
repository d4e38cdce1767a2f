"""The CPU a figure was measured on: its model name and whether it runs bfloat16 natively.

Without AMX or AVX512-BF16 units bfloat16 is emulated and several times slower than float32
(an AMD EPYC with AVX2: the side network's folded bfloat16 copy took the perception from 54 to
212 ms); the benchmarks print `cpu_description` beside their figures.
"""

from __future__ import annotations

import functools
import platform
from pathlib import Path

import torch

__all__ = ["cpu_bfloat16_units", "cpu_description", "cpu_model_name"]

BFLOAT16_CPU_FLAGS = ("amx_bf16", "avx512_bf16")
"""/proc/cpuinfo flags of the CPU units that run bfloat16 matrix products natively."""


@functools.lru_cache(maxsize=1)
def _cpuinfo() -> tuple[str, frozenset]:
    """(model name, flags) of the first CPU in /proc/cpuinfo; ("", {}) where it is unreadable."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return "", frozenset()
    fields = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip(), value.strip())
    return fields.get("model name", ""), frozenset(fields.get("flags", "").split())


def cpu_bfloat16_units() -> list[str] | None:
    """The BFLOAT16_CPU_FLAGS this CPU has; None where /proc/cpuinfo cannot tell (not Linux)."""
    _, flags = _cpuinfo()
    if not flags:
        return None
    return [f for f in BFLOAT16_CPU_FLAGS if f in flags]


def cpu_model_name() -> str:
    """This CPU's model name (/proc/cpuinfo, else what `platform` knows)."""
    return _cpuinfo()[0] or platform.processor() or platform.machine()


def cpu_description() -> str:
    """This CPU for a benchmark's header: model, torch's kernel level, bfloat16 units."""
    name = cpu_model_name()
    units = cpu_bfloat16_units()
    bf16 = "unknown" if units is None else (", ".join(units) or "none")
    return f"{name} (torch {torch.backends.cpu.get_cpu_capability()}; bfloat16 units: {bf16})"
