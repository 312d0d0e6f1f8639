"""Exceptions raised by frw. Every message says what is wrong, where, and how to fix it."""


class FrwError(Exception):
    """Base class of every frw error."""


class InputError(FrwError, ValueError):
    """Bad input: a malformed or non-physical scenario, bad data, an unusable argument."""


class FileError(FrwError, OSError):
    """A file that cannot be read or written (missing, unwritable, too large)."""
