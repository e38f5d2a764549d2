"""Shared building blocks of the schemas: frozen, unknown-key-rejecting models; finite numbers."""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict

#: A finite float; YAML strings such as ``"3.0"`` are rejected, not converted.
FiniteFloat = Annotated[float, Strict(), AllowInfNan(False)]
#: A finite float > 0.
PositiveFloat = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0)]
#: A finite float >= 0.
NonNegativeFloat = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]
#: A three-vector of finite floats.
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
StrictInt = Annotated[int, Strict()]
StrictBool = Annotated[bool, Strict()]

#: A field path below a model: keys (str) and list indices (int).
Loc = tuple["str | int", ...]


class Frozen(BaseModel):
    """Immutable schema model that rejects unknown keys."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class FieldProblems(ValueError):
    """Problems a model validator found, each at a field path below the model.

    Raised from a ``model_validator`` so that the loader can name the file line of each field
    (pydantic alone would blame the whole model). ``str()`` lists them for callers that
    validate without the loader.

    Parameters
    ----------
    items : list of (field path, message)
        Field path relative to the model being validated; message in the loader's style
        (``"value 3: ...; allowed: ..."``).
    """

    def __init__(self, items: list[tuple[Loc, str]]):
        self.items = [(tuple(loc), msg) for loc, msg in items]
        super().__init__("; ".join(f"{'.'.join(map(str, loc)) or '(here)'}: {msg}" for loc, msg in self.items))


def raise_problems(items: list[tuple[Loc, str]]) -> None:
    """Raise :class:`FieldProblems` if ``items`` is not empty."""
    if items:
        raise FieldProblems(items)
