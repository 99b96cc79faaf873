"""Errors a user can cause and fix. The CLI prints them as one line, without a traceback."""


class CogmodelError(Exception):
    """Base of every user-facing error: the message names the file and field at fault.

    The message is kept on one line whatever it quotes (a TOML key may hold a newline)."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).splitlines()))


class ProblemFileError(CogmodelError):
    """A problem file is malformed or describes a physically impossible scene."""


class DataFileError(CogmodelError):
    """A human-data file is malformed or does not match the problem set."""


class OptionError(CogmodelError):
    """A command-line option has a value the command cannot use."""


class OutputError(CogmodelError):
    """An output folder or file cannot be written (permissions, a file in the way, a full disk)."""


class CacheError(CogmodelError):
    """The disk cache cannot be used: its folder is not writable or an entry is not a file."""
