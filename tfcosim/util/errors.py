"""The one base class of every bad-input error: the command line reports it in
one line and exits 2. Anything else that escapes a command is a bug (exit 70)."""

__all__ = ["BadInput"]


class BadInput(ValueError):
    """Bad input from the user (an option, a file, a value): one line that names
    the thing and the value."""
