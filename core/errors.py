"""The one exception type the CLI reports as a message instead of a traceback."""


class UserError(Exception):
    """Bad input from a user (file, place, option): the message says what was wrong and what to do.

    Every layer raises a subclass of this for errors a user can fix, so the CLI
    prints one line and exits with code 2.
    """


class DatasetError(UserError):
    """A recorded dataset (core.dataset_format) that cannot be read, appended to or trained on."""


def confined_path(folders, value, where, field: str, error: type[UserError] = UserError):
    """`value`, a path read from the file `where`, as a path inside the first of `folders` (a Path or a
    list of them): a relative path that stays inside one of them once `..` and links are resolved.
    Anything else (absolute, escaping with `..`, not text) is refused with a one-line `error` naming the
    file, the field and the value."""
    from pathlib import Path

    folders = [Path(folders)] if isinstance(folders, str | Path) else [Path(f) for f in folders]
    if isinstance(value, str) and value and "\0" not in value and not Path(value).is_absolute():
        path = folders[0] / value
        resolved = path.resolve()
        if any(resolved.is_relative_to(f.resolve()) for f in folders):
            return path
    raise error(f"{where}: {field}={value!r}: a path outside {folders[0]} (expected a relative path inside the "
                "folder, without '..')")
