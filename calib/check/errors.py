"""The one error type of the regression checks."""

from ..tables.presets import TableError


class CheckError(TableError):
    """A check that cannot run as asked (a bad tolerance file, option or golden); the message
    is one line naming the file, key and valid range. The CLI exits 2 on it."""
