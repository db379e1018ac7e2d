"""The one exception type for mistakes a user can fix (bad option, file, shape, config).

The command line prints these as a single ``error: ...`` line and exits with status 2.
"""


class SpaceRLError(ValueError):
    """A user-facing error whose message says what is wrong and, where possible, what to do."""
