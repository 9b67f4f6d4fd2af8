"""The error a user's mistake raises: reported as one line, exit code 2."""


class UserError(Exception):
    pass
