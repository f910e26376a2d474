"""Errors the user sees as one line: the file (or thing) and the problem."""


class ModelError(Exception):
    """A model cannot be loaded or used.  ``str()`` is the one-line message."""

    def __init__(self, source: str, problem: str):
        super().__init__(f"{source}: {problem}")
        self.source = source
        self.problem = problem
