"""The one exception the modeler raises for bad input."""


class ModelerError(ValueError):
    """A user-facing error: the input is wrong, and the message says how.

    It is a `ValueError`, so callers that already catch those keep working;
    the command line turns it into one line on stderr and exit status 2.
    """
