"""``InputError``: the project's one exception class for bad input (files, arguments, data).

The console scripts (``structedit.cli_util.run_cli``) print an ``InputError`` (and an ``OSError``
such as a missing file) as one line and exit 2; any other exception is a bug and keeps its
traceback. It subclasses ``ValueError`` so that code catching ``ValueError`` still catches it.
"""
from __future__ import annotations


class InputError(ValueError):
    """Input that the project cannot use; the message says what is wrong (and names the file)."""
