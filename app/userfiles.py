"""Reading a file the user named (a vehicle, a profile): one size limit and one
wording of the errors, which name the file (and the row or key where it applies).
"""

from __future__ import annotations

from pathlib import Path


class UserFileError(ValueError):
    """A file the user named cannot be used; the message names it."""


def read_text(path: Path, where: str, max_bytes: int, kind: str, encoding="utf-8"):
    """The text of `path` (`where` names it in errors, `kind` says what such a
    file is: 'a vehicle file'); UserFileError if it cannot be read, is larger
    than max_bytes or is not text in `encoding`."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise UserFileError(f"cannot read {where}: {exc.strerror}") from None
    if size > max_bytes:
        raise UserFileError(
            f"{where} is {size} bytes; {kind} is at most {max_bytes} bytes"
        )
    try:
        return path.read_text(encoding=encoding)
    except (OSError, UnicodeDecodeError) as exc:
        raise UserFileError(f"cannot read {where}: {exc}") from None
