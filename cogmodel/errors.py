"""Errors a user can cause and fix. The CLI prints them as one line, without a traceback."""


class CogmodelError(Exception):
    """Base of every user-facing error: the message names the file and field at fault."""


class ProblemFileError(CogmodelError):
    """A problem file is malformed or describes a physically impossible scene."""


class DataFileError(CogmodelError):
    """A human-data file is malformed or does not match the problem set."""
