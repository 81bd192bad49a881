"""The machine fingerprint: what, besides the configuration, fixes a training run's bits.

A run is bit-reproducible on one machine type: the same CPU model and vector instruction set,
the same torch, the same thread count and, for the fused step, the same compiler (it compiles
for this CPU). :func:`machine_fingerprint` records those; every run writes it into its
``run.json`` (``machine``) and its summary row carries :func:`fingerprint_id` of it, so that the
CI check (:mod:`raddqn.check`) compares numbers exactly where the fingerprint matches its
reference's and statistically elsewhere.
"""

from __future__ import annotations

import hashlib
import json
import platform
from functools import cache
from pathlib import Path

import torch

from .fused import compiler_version

__all__ = ["machine_fingerprint", "fingerprint_id", "describe", "FIELDS"]

#: the fields of a fingerprint, in order
FIELDS = ("cpu_vendor", "cpu_model", "isa", "torch", "threads", "step", "compiler")
#: vector instruction sets, widest first, as /proc/cpuinfo's flags name them
_ISAS = ("avx512f", "avx2", "avx", "sse4_2", "asimd", "neon")


@cache
def _cpu() -> tuple[str, str, str]:
    vendor = model = ""
    flags: set[str] = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "vendor_id" and not vendor:
                vendor = value.strip()
            elif key in ("model name", "Model") and not model:
                model = value.strip()
            elif key in ("flags", "Features") and not flags:
                flags = set(value.split())
    except OSError:
        pass
    isa = next((f for f in _ISAS if f in flags), platform.machine())
    return vendor or platform.machine(), model or platform.processor(), isa


def machine_fingerprint(threads: int, step: str) -> dict:
    """This machine's fingerprint for runs trained with ``threads`` torch threads and the
    training ``step`` ("fused" or "reference"; the compiler counts only for the fused one)."""
    vendor, model, isa = _cpu()
    return {"cpu_vendor": vendor, "cpu_model": model, "isa": isa, "torch": torch.__version__,
            "threads": int(threads), "step": step,
            "compiler": compiler_version() if step == "fused" else None}


def fingerprint_id(fp: dict) -> str:
    """A short stable name of a fingerprint (12 hex digits of the sha256 of its JSON)."""
    text = json.dumps({k: fp.get(k) for k in FIELDS}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def describe(fp: dict) -> str:
    """A fingerprint in words: "GenuineIntel Xeon, avx512f, torch 2.13.0+cpu, 1 thread, fused
    step, c++ 12.2.0"."""
    t = fp["threads"]
    return (f"{fp['cpu_vendor']} {fp['cpu_model']}, {fp['isa']}, torch {fp['torch']}, "
            f"{t} thread{'' if t == 1 else 's'}, {fp['step']} step"
            + (f", {fp['compiler']}" if fp.get("compiler") else ""))
