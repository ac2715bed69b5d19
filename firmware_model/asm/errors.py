"""The assembler's one exception type: a diagnostic naming the file and line."""

from __future__ import annotations

__all__ = ["AsmError"]


class AsmError(ValueError):
    """A source line the assembler refuses, as ``file:line: message`` (one line).

    Parameters
    ----------
    message : str
        What is wrong.
    path : str, optional
        The source file (or a name the caller gives a string source).
    line : int, optional
        1-based line number in ``path``.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None) -> None:
        self.message, self.path, self.line = message, path, line
        where = f"{path or '<source>'}:{line}: " if line is not None else ""
        super().__init__(f"{where}{message}")

    def at(self, path: str, line: int) -> AsmError:
        """The same diagnostic, placed at ``path:line`` unless it already names a line."""
        if self.line is not None:
            return self
        return AsmError(self.message, path=path, line=line)
