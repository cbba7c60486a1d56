"""Errors that reach the user as one line: bad input (exit 2) and a run that fails (exit 3)."""


class CaseError(Exception):
    """Bad input: a case file, a key, a mesh or a folder. The message names where it is."""

    exit_code = 2


class RunFailure(Exception):
    """A run that cannot go on: non-finite values, a failed solve, a particle out of bounds."""

    exit_code = 3
