"""The one error type the command line turns into a clear message and a non-zero exit."""


class AlgaeError(Exception):
    """A problem with the user's input (a file, a column, a field) that the user can fix.

    Messages name the file, the column or the field and say what was expected, so that the
    command line can print them as they are.
    """
