"""Error classes of ros_fdsmc.

Every user-facing failure raises a subclass of :class:`FdsmcError`; the CLI prints its message
as one line and exits with status 2.
"""


class FdsmcError(Exception):
    """Base class of every error ros_fdsmc raises on purpose."""


class ParameterError(FdsmcError, ValueError):
    """A parameter is missing, malformed or outside its allowed range.

    The message names the parameter, the value given and what is allowed.
    """


class ParameterFileError(ParameterError):
    """A parameter file is missing or malformed."""


class DataError(FdsmcError, ValueError):
    """Input data (a series, a window, a message) cannot be used as asked."""


class BagError(FdsmcError):
    """A bag is missing, malformed, truncated, or would be overwritten."""


class GraphError(FdsmcError):
    """The node graph failed: a node died, peers never appeared, a timeout expired."""
