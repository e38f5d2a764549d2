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
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

from biped_ocp import progress
from biped_ocp.model.cache import BuildCache, expression_key

#: What the compiled functions are, in the words of the progress lines (by the function's name).
_LABELS = {"stiff_robot": "the step-1 simulator (stiff robot)",
           "elastic_robot": "the step-3 simulator (elastic robot)",
           "ocp_resim": "the OCP's open-loop re-simulator"}
#: Compile rate assumed before any compilation was timed in the cache folder [s per MB of C]
#: (gcc -O2 on a shared 2-core machine: about 10 s for the 0.7 MB of the biped's step-3 simulator).
_DEFAULT_S_PER_MB = 13.0
_TIMES_FILE = "compile_times.json"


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
def _compile_lock(path: Path, what: str = "it"):
    """An exclusive advisory lock on ``path`` (POSIX ``flock``; no lock where unavailable); a progress
    line while another process holds it (it is compiling ``what``)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a+b") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            with progress.stage(f"waiting for another process compiling {what}"):
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def label(name: str) -> str:
    """The compiled function ``name`` in words (``elastic_robot`` -> ``the step-3 simulator (elastic robot)``)."""
    if name in _LABELS:
        return _LABELS[name]
    if name.endswith("_at_point"):
        return f"the OCP's {name[:-len('_at_point')]} function at its collocation points"
    base, _, what = name.rpartition("_point_")
    return f"the OCP's per-point {what} of {base}" if base else name


def _timings() -> dict[str, dict[str, float]]:
    try:
        data = json.loads((cache_dir() / _TIMES_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def estimate_s(name: str, c_bytes: int) -> float:
    """Expected compile time of ``c_bytes`` of C for the function ``name`` [s]: at the rate of its last
    compilation in the cache folder, else of any timed one, else :data:`_DEFAULT_S_PER_MB`."""
    times = _timings()
    rates = [t["seconds"] / t["megabytes"] for t in times.values()
             if isinstance(t, dict) and t.get("megabytes", 0) > 0 and t.get("seconds", 0) > 0]
    own = times.get(name)
    if isinstance(own, dict) and own.get("megabytes", 0) > 0 and own.get("seconds", 0) > 0:
        rate = own["seconds"] / own["megabytes"]
    else:
        rate = sorted(rates)[len(rates) // 2] if rates else _DEFAULT_S_PER_MB
    return rate * c_bytes / 1e6


def _record(name: str, c_bytes: int, seconds: float) -> None:
    """Keep the compile time of ``name`` for the next estimate (best effort: a lost record only costs a guess)."""
    times = _timings()
    times[name] = {"seconds": round(seconds, 2), "megabytes": round(c_bytes / 1e6, 3)}
    path = cache_dir() / _TIMES_FILE
    partial = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        partial.write_text(json.dumps(times, indent=1, sort_keys=True), encoding="utf-8")
        os.replace(partial, path)
    except OSError:
        partial.unlink(missing_ok=True)


def _compile(functions: list[ca.Function], name: str, key: str, cc: str, lib: Path) -> str | None:
    """Generate C for ``functions`` and compile it to ``lib`` atomically; the error text or None."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_{key}.c", {"with_header": False})
        for fun in functions:
            cg.add(fun)
        cg.generate(tmp + os.sep)
        src = Path(tmp) / f"{name}_{key}.c"
        size = src.stat().st_size
        partial = lib.with_suffix(f".{os.getpid()}.tmp")
        start = time.perf_counter()
        try:
            with progress.stage(f"compiling {label(name)} to C ({size / 1e6:.1f} MB, not in the compile cache: "
                                f"a model or motion not run before; about {estimate_s(name, size):.0f} s)"):
                subprocess.run([cc, "-O2", "-fPIC", "-shared", str(src), "-o", str(partial), "-lm"], check=True,
                               capture_output=True, timeout=600)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as exc:
            detail = (getattr(exc, "stderr", b"") or b"").decode(errors="replace").strip().splitlines()
            partial.unlink(missing_ok=True)
            return (detail[-1] if detail else str(exc))[:160]
        os.replace(partial, lib)  # atomic: a crash never leaves a half-written library
    _record(name, size, time.perf_counter() - start)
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


#: The first function whose compilation failed in this process (empty: none yet); the warning is given once.
_FAILURE_WARNED: list[str] = []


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
            start = time.perf_counter()
            with _compile_lock(lib.with_suffix(".lock"), label(name)):  # parallel workers: one compiles, the others wait
                error = None if lib.exists() else _compile(functions, name, key, cc, lib)
            cache.compile_s += time.perf_counter() - start
    except OSError as exc:  # the cache folder cannot be made or written (a file in its place, no permission)
        error = f"the cache folder cannot be used: {exc.strerror or exc}: {exc.filename}; BIPED_OCP_CACHE moves it"
    if error is not None:
        if not _FAILURE_WARNED:  # once per process: a model has tens of functions, all failing alike
            _FAILURE_WARNED.append(name)
            cache.warn_once(f"compiling {name} with {cc} failed ({error}); falling back to CasADi's interpreted "
                            f"SX function (3-5x slower), and so for every function that fails to compile in this "
                            f"process (not reported again). Set BIPED_OCP_NO_COMPILE=1 to skip compilation.")
        return functions[0]
    return ca.external(name, str(lib))
