"""The one error type of the regression checks, and the TOML reader that raises it."""

import tomllib
from pathlib import Path

from ..tables.errors import TableError


class CheckError(TableError):
    """A check that cannot run as asked (a bad tolerance file, option or golden); the message
    is one line naming the file, key and valid range. The CLI exits 2 on it."""


def read_toml(path, what: str) -> dict:
    """The document of TOML file `path` (`what` it is, for the message), or CheckError."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as e:
        raise CheckError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise CheckError(f"{path}: not valid TOML ({e})") from None
