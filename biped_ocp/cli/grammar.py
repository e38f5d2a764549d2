"""The one argument grammar of every verb: positional ``dotted.path=value`` overrides, examples in help.

Every verb that takes a problem file takes its overrides the same way, as positional
``dotted.path=value`` arguments after the file (``compare`` after, or among, its units). These
helpers tell a unit from an override and check arguments before any work is done.
"""

from __future__ import annotations

import re

from biped_ocp.errors import UserError

#: A field path as the overrides spell it: dotted names, no ``+`` or ``@`` (those mark a unit).
_OVERRIDE_KEY = re.compile(r"^\s*[A-Za-z_][\w-]*(\s*\.\s*[A-Za-z_0-9][\w-]*)*\s*$")


def is_override(text: str) -> bool:
    """Whether ``text`` is a ``dotted.path=value`` override (and not a unit ``MOTOR+GEARHEAD@...``)."""
    key, sep, _ = text.partition("=")
    return bool(sep) and _OVERRIDE_KEY.match(key) is not None


def split_units(items: list[str]) -> tuple[list[str], list[str]]:
    """Split ``compare``'s positional arguments into units and overrides, in their order.

    A unit names a motor and a gearhead joined by ``+`` (``MOTOR+GEARHEAD[@hip=8,...]``); an
    override is ``dotted.path=value`` with no ``+`` or ``@`` before its ``=``.

    Raises
    ------
    UserError
        An argument that is neither (e.g. a literal ``...`` copied from the usage line), or no unit.
    """
    units, overrides = [], []
    for item in items:
        if is_override(item):
            overrides.append(item)
        elif "+" in item.partition("@")[0]:
            units.append(item)
        else:
            raise UserError(f"argument {item!r}: neither a unit nor an override; allowed: units MOTOR+GEARHEAD or "
                            "MOTOR+GEARHEAD@hip=8,knee=4,ankle=4 (catalog keys or order numbers) and overrides "
                            "dotted.path=value, e.g. biped-ocp compare problems/biobiped1_hopping_catalog.yaml "
                            "310007+166940 pipeline.duration_s=0.64")
    if not units:
        raise UserError("compare needs one or more units MOTOR+GEARHEAD (catalog keys or order numbers), e.g. "
                        "biped-ocp compare problems/biobiped1_hopping_catalog.yaml 310007+166940")
    return units, overrides


def example(*lines: str) -> str:
    """The epilog of a verb's ``--help`` (its last lines): one ``Example: <command>`` line per command."""
    return "\n\n".join(f"Example: {line}" for line in lines)
