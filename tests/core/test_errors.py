"""Errors carry their structure (subject, problem) and say what they are about."""
from game.core.errors import DisplayError, ModelError, OutputError, ViewerError


def test_an_error_is_one_line_with_its_parts_kept():
    error = ModelError("/tmp/a: b.bvh", "line 3: bad\nchannel")
    assert str(error) == "/tmp/a: b.bvh: line 3: bad\\x0achannel"
    assert error.source == error.subject == "/tmp/a: b.bvh"
    assert error.problem == "line 3: bad\\x0achannel"
    assert isinstance(error, ViewerError)


def test_errors_that_are_not_about_a_model_are_not_model_errors():
    for error in (DisplayError("window", "no display"), OutputError("/x.png", "cannot write")):
        assert isinstance(error, ViewerError) and not isinstance(error, ModelError)
