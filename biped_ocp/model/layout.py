"""Named slices of a flat vector (states, controls, parameters): never magic indices."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Layout:
    """Consecutive named blocks of a vector.

    Attributes
    ----------
    slices : dict of str -> slice
        Block name -> its slice of the vector.
    size : int
        Length of the vector.
    labels : tuple of str
        One label per entry, ``"block[member]"`` (or ``"block"`` for a scalar block).

    Examples
    --------
    >>> lay = Layout.of(q=2, v=2)
    >>> lay["v"], lay.size
    (slice(2, 4, None), 4)
    """

    slices: dict[str, slice]
    size: int
    labels: tuple[str, ...] = field(default=())

    @classmethod
    def of(cls, members: dict[str, tuple[str, ...]] | None = None, **sizes: int) -> "Layout":
        """Consecutive blocks of the given sizes, in order.

        Parameters
        ----------
        members : dict of str -> tuple of str, optional
            Names of the entries of a block (e.g. joint names), for the labels.
        **sizes : int
            Block name -> length.
        """
        members = members or {}
        out, labels, k = {}, [], 0
        for name, n in sizes.items():
            out[name] = slice(k, k + n)
            names = members.get(name)
            if names is not None and len(names) != n:
                raise ValueError(f"block {name!r}: {len(names)} member names for {n} entries")
            if n == 1 and names is None:
                labels.append(name)
            else:
                labels.extend(f"{name}[{names[i] if names else i}]" for i in range(n))
            k += n
        return cls(out, k, tuple(labels))

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]

    def __contains__(self, name: str) -> bool:
        return name in self.slices

    @property
    def names(self) -> tuple[str, ...]:
        """Block names in order."""
        return tuple(self.slices)

    def block_size(self, name: str) -> int:
        """Length of one block."""
        s = self.slices[name]
        return s.stop - s.start

    def split(self, vector) -> dict:
        """The blocks of ``vector`` (numpy or CasADi, first axis) by name."""
        return {name: vector[s] for name, s in self.slices.items()}
