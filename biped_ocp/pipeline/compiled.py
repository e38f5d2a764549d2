"""Compile CasADi ODE right-hand sides to C once and cache the shared library on disk.

The SX virtual machine costs about 15 us per right-hand side and 150 us per Jacobian of the
elastic biped; compiled code is 3-5x faster. The library is keyed by a hash of the function's
serialization, so a second run of the same problem (or a benchmark after warm-up) loads it in
milliseconds. Without a C compiler, or with ``BIPED_OCP_NO_COMPILE=1``, the SX function is used as is
(CasADi's virtual machine, 3-5x slower); a failed compilation warns once per cache and says so.
Loaded libraries are kept in the caller's :class:`~biped_ocp.model.cache.BuildCache`, not in a
module-level dictionary.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from biped_ocp.model.cache import BuildCache, expression_key


def cache_dir() -> Path:
    """Where compiled libraries are kept (``$BIPED_OCP_CACHE`` or ``~/.cache/biped_ocp``)."""
    root = os.environ.get("BIPED_OCP_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "biped_ocp")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    """The C compiler used, or None when compilation is off or impossible."""
    if os.environ.get("BIPED_OCP_NO_COMPILE", "") not in ("", "0"):
        return None
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


@contextlib.contextmanager
def _compile_lock(path: Path):
    """An exclusive advisory lock on ``path`` (POSIX ``flock``; no lock where unavailable)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _compile(functions: list[ca.Function], name: str, key: str, cc: str, lib: Path) -> str | None:
    """Generate C for ``functions`` and compile it to ``lib`` atomically; the error text or None."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_{key}.c", {"with_header": False})
        for fun in functions:
            cg.add(fun)
        cg.generate(tmp + os.sep)
        src = Path(tmp) / f"{name}_{key}.c"
        partial = lib.with_suffix(f".{os.getpid()}.tmp")
        try:
            subprocess.run([cc, "-O2", "-fPIC", "-shared", str(src), "-o", str(partial), "-lm"], check=True,
                           capture_output=True, timeout=600)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as exc:
            detail = (getattr(exc, "stderr", b"") or b"").decode(errors="replace").strip().splitlines()
            partial.unlink(missing_ok=True)
            return (detail[-1] if detail else str(exc))[:160]
        os.replace(partial, lib)  # atomic: a crash never leaves a half-written library
    return None


def dae_function(t: ca.SX, x: ca.SX, p: ca.SX, ode: ca.SX, name: str = "dae",
                 cache: BuildCache | None = None) -> ca.Function:
    """The DAE function ``(t, x, z, p, u) -> (ode, alg, quad, zero)`` an integrator takes, compiled if possible.

    Parameters
    ----------
    t, x, p : casadi.SX
        Time, state and parameter symbols.
    ode : casadi.SX
        Right-hand side.
    name : str
        Function name (a C identifier).
    cache : BuildCache, optional
        Keeps the loaded library (and remembers warnings); a fresh one when not given.

    Returns
    -------
    casadi.Function
        An external (compiled, with its Jacobian) or SX function.
    """
    e = ca.SX(0, 1)
    dae = ca.Function(name, [t, x, e, p, e], [ode, e, e, e], ca.dyn_in(), ca.dyn_out())
    cc = compiler()
    if cc is None:
        return dae
    cache = cache if cache is not None else BuildCache()
    key = expression_key(dae)
    return cache.get_or_build(("library", key), lambda: _load_or_compile([dae, dae.jacobian()], name, key, cc, cache))


def compiled_function(fun: ca.Function, cache: BuildCache | None = None) -> ca.Function:
    """``fun`` (an SX Function) compiled to C and loaded from the disk cache, if possible; else ``fun``.

    Only ``fun`` itself is compiled (not its derivatives): for functions that are evaluated, not
    differentiated further (e.g. the OCP's per-point Hessians, :mod:`biped_ocp.ocp.nlp`).
    """
    cc = compiler()
    if cc is None:
        return fun
    cache = cache if cache is not None else BuildCache()
    name = fun.name()
    key = expression_key(fun)
    return cache.get_or_build(("library", key), lambda: _load_or_compile([fun], name, key, cc, cache))


def _load_or_compile(functions: list[ca.Function], name: str, key: str, cc: str, cache: BuildCache) -> ca.Function:
    """The compiled library of ``functions`` (the first is returned) from the disk cache (compiled first if
    needed), or the first function itself."""
    error = None
    try:
        lib = cache_dir() / f"{name}_{key}.so"
        if not lib.exists():
            with _compile_lock(lib.with_suffix(".lock")):  # parallel workers: one compiles, the others wait
                error = None if lib.exists() else _compile(functions, name, key, cc, lib)
    except OSError as exc:  # the cache folder cannot be made or written (a file in its place, no permission)
        error = f"the cache folder cannot be used: {exc.strerror or exc}: {exc.filename}; BIPED_OCP_CACHE moves it"
    if error is not None:
        cache.warn_once(f"compiling {name} with {cc} failed ({error}); falling back to CasADi's interpreted "
                        f"SX function (3-5x slower). Set BIPED_OCP_NO_COMPILE=1 to skip compilation.")
        return functions[0]
    return ca.external(name, str(lib))
