"""The error a user's mistake raises: reported as one line, exit code 2."""
from pathlib import Path


class UserError(Exception):
    pass


def folder(path, option):
    """``path`` made if missing (with its parents); one line naming ``option`` if it cannot be."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{option} {path}: is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"{option} {path}: cannot create ({e.strerror})") from None
    return path
