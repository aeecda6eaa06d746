"""The error for bad input, as opposed to a bug.

Our readers and validators raise ``InputError`` for what the user can fix: a
malformed or missing file, a missing column, a parameter out of range, an
option that does not fit the others. ``attitude-fmu`` prints its message as
one line and exits with status 2; any other exception is a bug and ends the
command with its traceback.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input; the message says what and where, in one line.

    A message given with several lines is joined into one (``"; "`` between
    the lines), so that the command line can always print it as it is.
    """

    def __init__(self, message: str) -> None:
        lines = [line.strip() for line in str(message).splitlines() if line.strip()]
        super().__init__("; ".join(lines))
