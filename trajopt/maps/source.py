"""Reading a map's files: every failure an InputError that names the file and the problem."""

from __future__ import annotations

from pathlib import Path

from constraints import InputError

__all__ = ["read_text", "check_file", "as_path", "MAX_FILE_BYTES"]

#: the largest map file read (bytes): a bigger one is refused, not read
MAX_FILE_BYTES = 512 * 2**20


def as_path(path) -> Path:
    """A map file's path, or InputError naming ``path``."""
    if not isinstance(path, (str, Path)) or not str(path):
        raise InputError("path", f"expected a map file's path, got {path!r}")
    return Path(path)


def _check(path) -> Path:
    path = as_path(path)
    if not path.is_file():
        raise InputError(str(path), "no such file" if not path.exists() else "not a file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise InputError(str(path), f"{size / 2**20:.0f} MB, more than the {MAX_FILE_BYTES / 2**20:.0f} MB a map may have")
    return path


def read_text(path) -> str:
    """The text of a map file."""
    path = _check(path)
    try:
        return path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as e:
        raise InputError(str(path), f"not a text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise InputError(str(path), f"cannot be read ({e.strerror})") from None


def check_file(path) -> Path:
    """path, checked to be a readable file of at most MAX_FILE_BYTES."""
    return _check(path)
