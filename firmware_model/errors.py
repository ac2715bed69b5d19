"""Error types of the firmware model, one place (builtin subclasses).

A bad network-tables image raises a :class:`TableError` subclass whose message is one line,
``[file: ]field: what is wrong``; the CLI prints it and exits 1.  The class says what kind of
damage it is, so a test (or a boot monitor) can tell a truncated file from a stale CRC.
"""

from __future__ import annotations

__all__ = [
    "TableError", "TableTruncatedError", "TableMagicError", "TableVersionError",
    "TableSizeError", "TableCrcError", "TableFormatError", "TableLimitError",
    "TableConfigError", "TableValueError", "TableConsistencyError", "TableMismatchError",
]


class TableError(ValueError):
    """A network-tables image the firmware must not load.

    Parameters
    ----------
    field : str
        The header field or section the problem is in (e.g. ``"crc32"``, ``"n_rules"``).
    message : str
        What is wrong, one line.
    path : str, optional
        The file the image came from; prefixed to the message.
    """

    def __init__(self, field: str, message: str, *, path: str | None = None) -> None:
        self.field, self.message, self.path = field, message, path
        where = f"{path}: " if path else ""
        super().__init__(f"{where}{field}: {message}")

    def with_path(self, path: str) -> TableError:
        """The same error, naming the file ``path``."""
        return type(self)(self.field, self.message, path=str(path))


class TableTruncatedError(TableError):
    """The image ends before its header or before the length its header declares."""


class TableMagicError(TableError):
    """The image does not start with the tables magic: not a tables file."""


class TableVersionError(TableError):
    """The ABI version (or the header size it implies) is not the one this firmware reads."""


class TableSizeError(TableError):
    """Lengths disagree: trailing bytes, or a section's size or offset not what the counts imply."""


class TableCrcError(TableError):
    """The stored CRC-32 is not the CRC of the image: the file is damaged."""


class TableFormatError(TableError):
    """The number-format fields name no format, or one the image's word layout contradicts."""


class TableLimitError(TableError):
    """A count is absurd (beyond the documented limits); nothing is allocated for it."""


class TableConfigError(TableError):
    """A front-end configuration field (model case, SVF, RLS, window, alarm) is out of range."""


class TableValueError(TableError):
    """An array holds a value outside its domain (index, non-finite number, bad string)."""


class TableConsistencyError(TableError):
    """The arrays do not form one valid SONFIN network (dsp.sonfin_tables rejects them)."""


class TableMismatchError(TableError):
    """A valid image, but for another model case or feature count than the firmware expects."""
