"""Errors the user sees as one line: the file (or thing) and the problem."""


def printable(text: str) -> str:
    """One terminal-safe line: control characters (from a broken file's bytes,
    quoted in an importer message) become ``\\xNN`` escapes."""
    return "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in str(text))


class ModelError(Exception):
    """A model cannot be loaded or used.  ``str()`` is the one-line message."""

    def __init__(self, source: str, problem: str):
        source, problem = printable(source), printable(problem)
        super().__init__(f"{source}: {problem}")
        self.source = source
        self.problem = problem
