"""What a result was computed with: the machine, the interpreter and the numerical libraries.

An IPOPT solve of a non-convex problem follows a path that depends on every floating-point
operation on the way; the same build on the same kind of machine gives the same optimum, another
CasADi release (it carries IPOPT, MUMPS and their BLAS) or another CPU may not. The signature is
recorded beside every optimum so that two results can be told apart by what made them.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

#: Distributions whose versions enter the signature.
_PACKAGES = ("casadi", "numpy", "scipy", "pin")


def _cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` says."""
    info = Path("/proc/cpuinfo")
    if info.exists():
        for line in info.read_text(errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def _numpy_blas() -> str:
    """numpy's BLAS: library, version, kernel architecture and thread count."""
    try:
        import numpy  # noqa: F401  (threadpoolctl sees the BLAS of loaded libraries only)
        from threadpoolctl import threadpool_info
    except ImportError:  # pragma: no cover
        return "unknown"
    blas = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    return "; ".join(f"{i.get('internal_api')} {i.get('version')} ({i.get('architecture')}, "
                     f"{i.get('num_threads')} threads)" for i in blas) or "unknown"


def signature() -> dict:
    """The machine and library signature of this process: CPU, architecture, Python, the numerical
    packages' versions and numpy's BLAS. (IPOPT runs on MUMPS and the single-threaded OpenBLAS that
    the CasADi wheel carries: its version says which.)"""
    return {"cpu": _cpu_model(), "machine": platform.machine(), "python": platform.python_version(),
            "packages": {name: _version(name) for name in _PACKAGES}, "numpy_blas": _numpy_blas()}
