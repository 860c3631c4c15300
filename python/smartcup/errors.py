"""The one exception type that the CLI turns into a one-line error message, and the one
way an input file is read into memory with its failures turned into it."""

from __future__ import annotations

import os
from pathlib import Path


class SmartcupError(Exception):
    """A user-facing error: bad input, a missing tool, a refused export.

    The CLI prints ``smartcup: error: <message>`` and exits with status 2;
    no traceback reaches the user.
    """


class DatasetError(SmartcupError):
    """A dataset file is malformed; the message names file, row and column."""


class ModelFileError(SmartcupError):
    """A model file is missing, truncated, corrupt or of an unknown format."""


class MismatchError(SmartcupError):
    """Bit-exactness verification found a difference."""


def read_input_file(path: str | os.PathLike[str], what: str,
                    error: type[SmartcupError] = SmartcupError) -> bytes:
    """The bytes of an input file; a missing, directory or unreadable path raises ``error``
    with a one-line message that names the path and says what was expected (``what``)."""
    p = str(path)
    try:
        return Path(p).read_bytes()
    except FileNotFoundError:
        raise error(f"{p}: {what} not found") from None
    except IsADirectoryError:
        raise error(f"{p}: is a directory, not a {what}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc.strerror}") from None
