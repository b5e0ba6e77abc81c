"""The project's error types. Each message is one line that names the problem and the way out.

Library code raises these (never ``sys.exit`` or a bare ``Exception``); the command lines turn
them into one line on stderr and exit status 2.
"""


class ComcError(ValueError):
    """Base of every error that a user can fix by changing the input."""


class ParameterError(ComcError):
    """A model or demand parameter is out of its valid range; the message names it."""


class ScenarioError(ComcError):
    """A scenario cannot be found or its file is malformed; the message names the field."""
