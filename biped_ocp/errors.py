"""Exceptions for user mistakes (the CLI turns them into a message and exit code 2), a lost worker
process (message, exit code 1), and the interruption by a signal."""

from __future__ import annotations

import signal
from typing import ClassVar


class Interrupted(BaseException):
    """SIGINT or SIGTERM, raised in the main thread so that ``finally`` blocks clean up.

    A BaseException of our own (not KeyboardInterrupt), so that nothing in between (click's own
    Ctrl-C handling, a library's ``except KeyboardInterrupt``) swallows or reprints it. The CLI's
    signal handler raises it and records the signal in :attr:`last_signal`: compiled code that
    swallows the exception (IPOPT inside CasADi returns a status instead) can be told apart from a
    failure by it.
    """

    last_signal: ClassVar[int | None] = None

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        """128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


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


class WorkerLost(UserError):
    """A forked worker process died before returning its job (a signal: the out-of-memory killer, a
    ``kill``). Not the user's mistake, but a complete message: the CLI prints it and exits 1."""

    exit_code = 1
