"""The one exception type for bad input, so the command line can report it in one sentence."""


class InputError(ValueError):
    """A user-supplied value, file or setting is invalid.

    The message is one sentence naming the field, the offending value and what is allowed.
    The command line prints it and exits with status 2, without a traceback.
    """
