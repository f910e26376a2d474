"""Errors the user sees as one line: the subject (a file, the window, ...)
and the problem.  They carry that structure (``subject``, ``problem``), so
nothing has to take a message apart again; ``str()`` is the one line.

- :class:`ModelError`: a model file cannot be loaded or used.
- :class:`DisplayError`: no window or OpenGL context (not about a model).
- :class:`OutputError`: a file the viewer writes (screenshot, pose export) cannot be written.

The command line catches :class:`ViewerError` and prints the line.
"""


def printable(text: str) -> str:
    """One terminal-safe line: control characters (from a broken file's bytes,
    quoted in an importer message) become ``\\xNN`` escapes."""
    return "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in str(text))


class ViewerError(Exception):
    """A problem the user can act on.  ``str()`` is ``"<subject>: <problem>"``."""

    def __init__(self, subject: str, problem: str):
        subject, problem = printable(subject), printable(problem)
        super().__init__(f"{subject}: {problem}")
        self.subject = subject
        self.problem = problem


class ModelError(ViewerError):
    """A model cannot be loaded or used; ``source`` is the file as given."""

    def __init__(self, source: str, problem: str):
        super().__init__(source, problem)
        self.source = self.subject


class DisplayError(ViewerError):
    """No window or OpenGL context here; ``subject`` is "window" or "OpenGL"."""


class OutputError(ViewerError):
    """A file the viewer writes cannot be written; ``subject`` is its path."""
