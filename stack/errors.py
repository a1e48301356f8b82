"""The one exception type the CLI reports as a message instead of a traceback."""


class UserError(Exception):
    """Bad input from a user (file, place, option): the message says what was wrong and what to do.

    Every layer raises a subclass of this for errors a user can fix, so the CLI
    prints one line and exits with code 2.
    """
