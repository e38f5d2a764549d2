"""A store of solved optima, so that a neighbouring problem (a changed bound, design or unit) gets the
nearest stored optimum as one more start.

Where: ``$BIPED_OCP_OPTIMA`` or ``<cache>/optima`` (the cache is ``$BIPED_OCP_CACHE`` or
``~/.cache/biped_ocp``), one ``.npz`` file per optimum (its decision blocks and its multipliers) beside a ``.json``
file (what was solved). A stored start whose problem has the same NLP structure starts from the
optimum's multipliers too (primal-dual): at distance 0 it is a KKT point, which IPOPT confirms.

What "nearest" means: two problems are neighbours when everything that shapes the NLP is equal
(robot, actuators, contact, the ``ocp`` section's structure: mesh, scheme, symmetry, which groups and
costs are on, every integer and string), and only real numbers differ (bounds, weights, contact
values, springs, lever ratios, motor data). Among neighbours the nearest has the smallest root mean
square of the relative differences of those numbers; an exact match has distance 0.

The stored start is solved *beside* the problem's own starts, never instead of them: the reported
optimum is the best of all, so it is never worse than the cold starts alone, and the start's source
(file and distance) is recorded in the outcome.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.spec.loader import LoadedProblem

#: Environment variable naming the store's folder.
STORE_ENV = "BIPED_OCP_OPTIMA"
#: Stored optima kept per NLP structure (the oldest are removed beyond it).
KEEP_PER_STRUCTURE = 32
#: Prefix of the multipliers' arrays in an optimum's ``.npz`` file (after it: ``g:<group>`` or ``x:<block>``).
MULTIPLIER_PREFIX = "lam:"


def store_dir() -> Path:
    """The store's folder (``$BIPED_OCP_OPTIMA``, else ``<cache>/optima``)."""
    env = os.environ.get(STORE_ENV)
    if env:
        return Path(env)
    cache = os.environ.get("BIPED_OCP_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "biped_ocp")
    return Path(cache) / "optima"


def _split(obj, path: str = "") -> tuple[object, dict[str, float]]:
    """The structure of a JSON value (every real number replaced by ``"#"``) and its real numbers by path."""
    if isinstance(obj, dict):
        parts = {k: _split(v, f"{path}.{k}") for k, v in sorted(obj.items())}
        return {k: s for k, (s, _) in parts.items()}, {p: x for _, n in parts.values() for p, x in n.items()}
    if isinstance(obj, list):
        parts = [_split(v, f"{path}.{i}") for i, v in enumerate(obj)]
        return [s for s, _ in parts], {p: x for _, n in parts for p, x in n.items()}
    if isinstance(obj, float):
        return "#", {path: obj}
    return obj, {}


#: Fields of the ``ocp`` section that do not shape the final NLP (how it is reached and checked).
_PATH_FIELDS = {"continuation", "starts", "step_control", "resimulation", "elastic", "settle_cycles", "initial_guess"}


def fingerprint(loaded: LoadedProblem) -> tuple[str, dict[str, float]]:
    """The NLP structure's hash (24 hex digits) and the problem's real numbers by field path."""
    problem = loaded.problem
    dump = problem.model_dump(mode="json", exclude={"pipeline", "report", "description", "name", "sizing"})
    dump["ocp"] = {k: v for k, v in dump["ocp"].items() if k not in _PATH_FIELDS}
    dump["driver_current_a"] = problem.sizing.current_limit_a
    structure, numbers = _split(dump)
    digest = hashlib.sha256(json.dumps(structure, sort_keys=True).encode()).hexdigest()[:24]
    return digest, numbers


def distance(a: dict[str, float], b: dict[str, float]) -> float:
    """Root mean square of the relative differences of two problems' real numbers [1]."""
    if not a:
        return 0.0
    rel = [(a[k] - b[k]) / max(abs(a[k]), abs(b[k]), 1e-12) for k in a]
    return float(math.sqrt(sum(r * r for r in rel) / len(rel)))


@dataclass(frozen=True)
class StoredOptimum:
    """A stored optimum: its decision blocks, objective, file and distance to the problem asked for, and
    its multipliers (physical, ``Nlp.physical_multipliers``; empty for an optimum stored without them)."""

    values: dict
    objective: float
    path: Path
    distance: float
    multipliers: dict = field(default_factory=dict)

    def source(self) -> str:
        """Where the start came from, in words."""
        return (f"the stored optimum {self.path.name} (objective {self.objective:.6g}, distance "
                f"{self.distance:.3g}: root mean square of the relative differences of the problems' numbers)")


def write_failure(root: Path, exc: OSError) -> str:
    """The paragraph that says the store of optima at ``root`` could not be written (``exc``) and what to do."""
    reason = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded",
              errno.EROFS: "read-only file system", errno.EACCES: "permission denied"}.get(exc.errno) \
        or exc.strerror or str(exc)
    where = f" ({exc.filename})" if exc.filename else ""
    return (f"the store of optima {root} cannot be written: {reason}{where}. This optimum is not stored, so a "
            "neighbouring problem will not start from it; the result of this solve is not affected. Free some "
            f"space there, or set {STORE_ENV} to a folder on another disk (ocp.starts.from_store: false turns "
            "the store off).")


class OptimumStore:
    """The optima of one store folder.

    Parameters
    ----------
    root : Path, optional
        Default :func:`store_dir`.
    """

    def __init__(self, root: Path | None = None) -> None:
        self.root = Path(root) if root is not None else store_dir()

    def nearest(self, loaded: LoadedProblem) -> StoredOptimum | None:
        """The stored optimum of the nearest neighbour of ``loaded`` (None: no neighbour stored, or the store
        cannot be read)."""
        digest, numbers = fingerprint(loaded)
        best = None
        for meta_path in sorted(self.root.glob(f"{digest}-*.json")):
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if set(meta.get("numbers", {})) != set(numbers):
                continue
            d = distance(numbers, meta["numbers"])
            if best is None or d < best[0]:
                best = (d, meta_path, meta)
        if best is None:
            return None
        d, meta_path, meta = best
        try:
            with np.load(meta_path.with_suffix(".npz")) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError):
            return None
        values = {k: v for k, v in arrays.items() if not k.startswith(MULTIPLIER_PREFIX)}
        lam = {k[len(MULTIPLIER_PREFIX):]: v for k, v in arrays.items() if k.startswith(MULTIPLIER_PREFIX)}
        return StoredOptimum(values=values, objective=float(meta["objective"]), path=meta_path, distance=d,
                             multipliers=lam)

    def put(self, loaded: LoadedProblem, res: SolveResult, multipliers: dict | None = None) -> Path | None:
        """Store a solved optimum of ``loaded`` (its blocks, its physical ``multipliers`` where given, and
        what was solved); the file's path, or None
        where the store cannot be written (a read-only or full disk: the solve's result is not affected;
        a ``RuntimeWarning`` of one paragraph names the folder, the reason and ``$BIPED_OCP_OPTIMA``, and
        no partial file is left)."""
        digest, numbers = fingerprint(loaded)
        key = hashlib.sha256(json.dumps(numbers, sort_keys=True).encode()).hexdigest()[:12]
        base = self.root / f"{digest}-{key}"
        parts: list[Path] = []
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=self.root, suffix=".npz", delete=False) as f:
                parts.append(Path(f.name))
                arrays = {k: np.asarray(v) for k, v in res.values.items()}
                arrays.update({MULTIPLIER_PREFIX + k: np.asarray(v) for k, v in (multipliers or {}).items()})
                np.savez(f, **arrays)
            os.replace(f.name, base.with_suffix(".npz"))
            meta = {"problem": loaded.problem.name, "objective": res.objective, "status": res.status,
                    "numbers": numbers}
            tmp = base.with_suffix(".json.part")
            parts.append(tmp)
            tmp.write_text(json.dumps(meta), encoding="utf-8")
            os.replace(tmp, base.with_suffix(".json"))
            self._prune(digest)
        except OSError as exc:
            for part in parts:  # a temporary file cut short by a full disk
                part.unlink(missing_ok=True)
            warnings.warn(write_failure(self.root, exc), RuntimeWarning, stacklevel=2)
            return None
        return base.with_suffix(".json")

    def _prune(self, digest: str) -> None:
        metas = sorted(self.root.glob(f"{digest}-*.json"), key=lambda p: p.stat().st_mtime)
        for old in metas[:-KEEP_PER_STRUCTURE]:
            for p in (old, old.with_suffix(".npz")):
                p.unlink(missing_ok=True)
