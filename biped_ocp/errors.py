"""Exceptions for user mistakes: the CLI turns them into a message and exit code 2."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in user input (problem file, catalog file, reference data, CLI argument).

    The message is complete and meant for the user; the CLI prints it without a traceback
    and exits with :attr:`exit_code`.
    """

    exit_code = 2


class SpecError(UserError):
    """One or more problems in a problem file; ``str()`` lists all of them."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class CatalogError(UserError):
    """A catalog file or row that cannot be used (missing column, bad value, unknown key)."""


class ReferenceDataError(UserError):
    """A reference-motion file that is missing, empty or malformed."""
