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


class DiskFullError(BagError):
    """The bag's device is full: the bag was closed with what was written (message says
    which bag, which device and how much)."""


class GraphError(FdsmcError):
    """The node graph failed: a node died, peers never appeared, a timeout expired."""


class NodeDiedError(GraphError):
    """A node exited with a non-zero status; ``node`` names it, ``log_tail`` shows its end."""

    def __init__(self, message: str, node: str, log_tail: str) -> None:
        super().__init__(message)
        self.node, self.log_tail = node, log_tail


class PeersMissingError(GraphError):
    """The peers of a split part did not appear within ``peer_timeout``; ``missing`` names them."""

    def __init__(self, message: str, missing: list[str]) -> None:
        super().__init__(message)
        self.missing = missing
