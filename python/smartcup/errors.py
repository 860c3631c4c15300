"""The one exception type that the CLI turns into a one-line error message."""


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
