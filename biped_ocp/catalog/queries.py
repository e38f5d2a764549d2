"""The assembled :class:`Catalog`: lookups by key, alias or order number, compatibility, filters."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType

from biped_ocp.catalog.records import (
    Gearhead,
    Motor,
)
from biped_ocp.errors import CatalogError


class _Index:
    """Name -> record lookup with aliases, case-insensitive fallback and close-match suggestions."""

    def __init__(self, records: Sequence[Motor | Gearhead], kind: str):
        self.kind = kind
        self.exact: dict[str, Motor | Gearhead] = {}
        for record in records:
            self.exact[record.key] = record
        for record in records:
            for alias in record.aliases:
                self.exact.setdefault(alias, record)
        self.folded = {name.casefold(): rec for name, rec in self.exact.items()}

    def get(self, name: str) -> Motor | Gearhead:
        name = str(name).strip()
        for candidate in (name, "MM_" + name):
            if candidate in self.exact:
                return self.exact[candidate]
            if candidate.casefold() in self.folded:
                return self.folded[candidate.casefold()]
        close = difflib.get_close_matches(name, list(self.exact), n=5, cutoff=0.6)
        hint = f" Close matches: {', '.join(close)}." if close else ""
        raise CatalogError(
            f"unknown {self.kind} {name!r}: not a key or order number of the catalog.{hint} "
            f"List the catalog with 'biped-ocp catalog list'."
        )


class Catalog:
    """Motors, gearheads and which gearheads mount on which motor.

    Parameters
    ----------
    motors, gearheads : sequence of Motor / Gearhead
        The records (keys unique).
    compatibility : Mapping[str, Sequence[str]]
        Motor key -> keys of the gearheads that mount on it.
    description : str
        What the catalog is (shown by the CLI).
    sources : Mapping[str, str]
        Source id -> citation, for the provenance marks.
    reference_drive : tuple of (motor key, gearhead key), optional
        The paper's drive (RE 30 310007 + GP 32 C 166940 in the shipped catalog).
    """

    def __init__(
        self,
        motors: Sequence[Motor],
        gearheads: Sequence[Gearhead],
        compatibility: Mapping[str, Sequence[str]],
        *,
        description: str = "",
        sources: Mapping[str, str] | None = None,
        reference_drive: tuple[str, str] | None = None,
    ):
        self.motors: tuple[Motor, ...] = tuple(motors)
        self.gearheads: tuple[Gearhead, ...] = tuple(gearheads)
        self._motor_index = _Index(self.motors, "motor")
        self._gearhead_index = _Index(self.gearheads, "gearhead")
        self._compat: dict[str, tuple[str, ...]] = {
            m.key: tuple(dict.fromkeys(compatibility.get(m.key, ()))) for m in self.motors
        }
        self.description = description
        self.sources = MappingProxyType(dict(sources or {}))
        self._reference = reference_drive

    def __repr__(self) -> str:
        return f"Catalog({len(self.motors)} motors, {len(self.gearheads)} gearheads, {self.n_pairs} pairs)"

    @property
    def n_pairs(self) -> int:
        """Number of (motor, compatible gearhead) pairs."""
        return sum(len(v) for v in self._compat.values())

    def pairs(self) -> list[tuple[int, int]]:
        """(motor index, gearhead index) into :attr:`motors` / :attr:`gearheads` of every compatible pair."""
        gear_pos = {g.key: i for i, g in enumerate(self.gearheads)}
        return [(i, gear_pos[k]) for i, m in enumerate(self.motors) for k in self._compat[m.key] if k in gear_pos]

    def motor(self, key: str | Motor) -> Motor:
        """Motor by key, alias or order number; unknown names raise :class:`CatalogError` with close matches."""
        if isinstance(key, Motor):
            return key
        return self._motor_index.get(key)  # type: ignore[return-value]

    def gearhead(self, key: str | Gearhead) -> Gearhead:
        """Gearhead by key, alias or order number; unknown names raise :class:`CatalogError`."""
        if isinstance(key, Gearhead):
            return key
        return self._gearhead_index.get(key)  # type: ignore[return-value]

    def compatible_gearheads(self, motor: str | Motor) -> tuple[Gearhead, ...]:
        """Gearheads that mount on ``motor`` (possibly none)."""
        keys = self._compat.get(self.motor(motor).key, ())
        return tuple(self.gearhead(k) for k in keys)

    def fits(self, motor: str | Motor, gearhead: str | Gearhead) -> bool:
        """True if ``gearhead`` mounts on ``motor``."""
        return self.gearhead(gearhead).key in self._compat.get(self.motor(motor).key, ())

    def require_fit(self, motor: str | Motor, gearhead: str | Gearhead) -> None:
        """Raise :class:`CatalogError` if ``gearhead`` does not mount on ``motor``."""
        m, g = self.motor(motor), self.gearhead(gearhead)
        if not self.fits(m, g):
            families = sorted({x.family or "(family unknown)" for x in self.compatible_gearheads(m)})
            raise CatalogError(
                f"gearhead {g.key} ({g.family or 'family unknown'}) does not fit motor {m.key}; "
                + (
                    f"compatible families: {', '.join(families)}."
                    if families
                    else "no compatible gearhead is known for this motor."
                )
            )

    def filter_motors(
        self,
        *,
        family: str | None = None,
        voltage: float | None = None,
        max_mass: float | None = None,
        min_power: float | None = None,
        commutation: str | None = None,
    ) -> tuple[Motor, ...]:
        """Motors matching every given filter.

        Parameters
        ----------
        family : str, optional
            Family name, case-insensitive (``RE``, ``EC flat``, ...).
        voltage : float, optional
            Nominal voltage [V] (exact match within 1 mV).
        max_mass : float, optional
            Upper bound on the motor mass [kg]; motors of unknown mass are left out.
        min_power : float, optional
            Lower bound on :attr:`Motor.nominal_power` [W]; unknown power is left out.
        commutation : str, optional
            ``DC`` or ``BLDC``.
        """
        out = []
        for m in self.motors:
            if family is not None and m.family.casefold() != family.strip().casefold():
                continue
            if voltage is not None and not abs(m.nominal_voltage - voltage) <= 1e-3:
                continue
            if max_mass is not None and not m.mass <= max_mass:
                continue
            if min_power is not None and not m.nominal_power >= min_power:
                continue
            if commutation is not None and m.commutation.casefold() != commutation.casefold():
                continue
            out.append(m)
        return tuple(out)

    def subset(self, motors: Iterable[str | Motor]) -> Catalog:
        """Catalog restricted to the given motors (with all their compatible gearheads)."""
        chosen = [self.motor(m) for m in motors]
        keys = {m.key for m in chosen}
        gear_keys = {g for k in keys for g in self._compat[k]}
        gearheads = [g for g in self.gearheads if g.key in gear_keys]
        compat = {k: self._compat[k] for k in keys}
        return Catalog(
            chosen,
            gearheads,
            compat,
            description=self.description,
            sources=self.sources,
            reference_drive=self._reference,
        )

    @property
    def reference_drive(self) -> tuple[Motor, Gearhead] | None:
        """The paper's reference drive (motor, gearhead), if the catalog names one."""
        if self._reference is None:
            return None
        return self.motor(self._reference[0]), self.gearhead(self._reference[1])
