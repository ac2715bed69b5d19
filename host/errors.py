"""Error types of the host tools; the CLI prints one line and exits 1 on these."""

from __future__ import annotations

from pathlib import Path

__all__ = ["MissingExtra", "RecordingError"]


class RecordingError(ValueError):
    """A recording (or an imported file) is malformed.

    Carries the ``path``, and the 1-based ``line`` or the header/column ``field`` where the
    problem is, so the message reads ``file:line: what is wrong``.
    """

    def __init__(self, path: str | Path | None, message: str, *, line: int | None = None,
                 field: str | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.field = field
        self.message = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = self.path or "<recording>"
        if self.line is not None:
            where += f":{self.line}"
        if self.field is not None:
            where += f": field {self.field!r}"
        return f"{where}: {self.message}"


class MissingExtra(RuntimeError):
    """An optional dependency group (a ``pip install 'rotorfdi[EXTRA]'`` extra) is missing.

    ``str()`` is the one line the CLI prints: what needs it and the command that installs it.
    """

    def __init__(self, extra: str, what: str):
        self.extra = extra
        super().__init__(f"{what} needs the '{extra}' extra: pip install 'rotorfdi[{extra}]'")
