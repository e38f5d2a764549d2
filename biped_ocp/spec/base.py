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


class Frozen(BaseModel):
    """Immutable schema model that rejects unknown keys."""

    model_config = ConfigDict(extra="forbid", frozen=True)
