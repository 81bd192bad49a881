"""The machine's C++ compiler: which one builds the fused step and what it says it is.

:func:`find_compiler` finds ``$CXX``, else ``c++``, else ``g++`` on PATH; :func:`version_output`
is its ``--version`` text (part of the hash under which :mod:`raddqn.agent.fused` caches the
compiled step) and :func:`compiler_version` its first line (part of the machine fingerprint of
fused-step runs, :mod:`raddqn.agent.fingerprint`). This module imports neither torch nor the
trainer, so that reading the compiler costs no more than running it.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess

__all__ = ["find_compiler", "version_output", "compiler_version"]


def find_compiler() -> str | None:
    """The path of the C++ compiler: ``$CXX`` when set (None if it is not on PATH), else
    ``c++``, else ``g++``; None without one."""
    cxx = os.environ.get("CXX") or "c++"
    return shutil.which(cxx) or (None if os.environ.get("CXX") else shutil.which("g++"))


def version_output(cxx: str) -> str:
    """What ``cxx --version`` prints on stdout; RuntimeError with a one-line reason if it
    cannot be run."""
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True,
                              timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as e:
        raise RuntimeError(f"{cxx} --version failed: {e}") from None


@functools.cache
def compiler_version() -> str | None:
    """The first line of the compiler's ``--version`` (None without a compiler or when it
    cannot be run): part of the machine fingerprint of fused-step runs."""
    cxx = find_compiler()
    if cxx is None:
        return None
    try:
        out = version_output(cxx)
    except RuntimeError:
        return None
    return (out.splitlines() or [""])[0].strip() or None
