"""The machine fingerprint: what, besides the configuration, fixes a training run's bits.

:func:`machine_fingerprint` records the machine (CPU vendor, model and widest vector
instruction set, whether it has fused multiply-add, the architecture, torch, the thread count,
the training step and, for the fused step, the compiler); every run writes it into its
``run.json`` (``machine``). :func:`fingerprint_id` names the part of it that fixes the bits
(:data:`BITS`), and each run's summary row carries that name, so that the CI check
(:mod:`raddqn.study.check`) compares numbers exactly where it matches its reference's and
statistically elsewhere:

- the **reference step** (PyTorch's kernels, chosen per CPU and thread count): CPU vendor,
  model and vector instruction set, torch, threads;
- the **fused step** writes every rounding in its source (:mod:`raddqn.agent.fused`), so its bits do
  not depend on the CPU's model, vector width or thread count: the architecture, hardware FMA,
  torch (the random streams, the initial weights, the floor's tables) and the compiler. An Intel
  Xeon with AVX-512 and an AMD EPYC with AVX2 gave the same 96 numbers of the CI check to the
  last bit (2026-12-17), and builds of every vector width give the same runs (tested).
"""

from __future__ import annotations

import hashlib
import json
import platform
from functools import cache
from pathlib import Path

import torch

from .compiler import compiler_version

__all__ = ["machine_fingerprint", "fingerprint_id", "describe", "FIELDS", "BITS"]

#: the fields of a fingerprint, in order
FIELDS = ("cpu_vendor", "cpu_model", "isa", "fma", "arch", "torch", "threads", "step",
          "compiler")
#: per training step, the fields that fix a run's bits (what :func:`fingerprint_id` names)
BITS = {"reference": ("cpu_vendor", "cpu_model", "isa", "torch", "threads", "step"),
        "fused": ("arch", "fma", "torch", "step", "compiler")}
#: vector instruction sets, widest first, as /proc/cpuinfo's flags name them
_ISAS = ("avx512f", "avx2", "avx", "sse4_2", "asimd", "neon")


@cache
def _cpu() -> tuple[str, str, str, bool]:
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
    fma = "fma" in flags or platform.machine() in ("aarch64", "arm64")  # AArch64 always has it
    return vendor or platform.machine(), model or platform.processor(), isa, fma


def machine_fingerprint(threads: int, step: str) -> dict:
    """This machine's fingerprint for runs trained with ``threads`` torch threads and the
    training ``step`` ("fused" or "reference"; the compiler counts only for the fused one)."""
    vendor, model, isa, fma = _cpu()
    return {"cpu_vendor": vendor, "cpu_model": model, "isa": isa, "fma": fma,
            "arch": platform.machine(), "torch": torch.__version__, "threads": int(threads),
            "step": step, "compiler": compiler_version() if step == "fused" else None}


def fingerprint_id(fp: dict) -> str:
    """A short stable name of what fixes a run's bits (12 hex digits of the sha256 of the JSON
    of the fingerprint's :data:`BITS` fields for its step)."""
    keys = BITS.get(fp.get("step"), FIELDS)
    text = json.dumps({k: fp.get(k) for k in keys}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def describe(fp: dict) -> str:
    """What a fingerprint's bits hold for, in words: "GenuineIntel Xeon, avx512f, torch
    2.13.0+cpu, 1 thread, reference step"; for the fused step the class of machines, "x86_64
    with FMA, torch 2.13.0+cpu, fused step, c++ 12.2.0"."""
    if fp.get("step") == "fused":
        return (f"{fp.get('arch')} {'with' if fp.get('fma') else 'without'} FMA, torch "
                f"{fp['torch']}, fused step" + (f", {fp['compiler']}" if fp.get("compiler") else ""))
    t = fp["threads"]
    return (f"{fp['cpu_vendor']} {fp['cpu_model']}, {fp['isa']}, torch {fp['torch']}, "
            f"{t} thread{'' if t == 1 else 's'}, {fp['step']} step")
