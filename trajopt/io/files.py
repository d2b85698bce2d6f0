"""Writing outputs safely: every target checked before any work, all files or none."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from constraints import InputError

from .signals import held

__all__ = ["check_targets", "write_all"]


def check_targets(targets: dict, inputs=()):
    """Fail before any work is written: every output must be a regular file (or a new name) in
    an existing folder, no two outputs the same file, and none of them an input. inputs: the
    task file's path, or (path, what it is) pairs (a map file the task reads)."""
    pairs = [(p, "the task file") if not isinstance(p, tuple) else p for p in inputs if p]
    read = {Path(p).resolve(): what for p, what in pairs}
    seen = {}
    for option, path in targets.items():
        if path is None:
            continue
        key = Path(path).resolve()
        if key in read:
            raise InputError(option, f"{path} is {read[key]}: an output never replaces an input")
        if key in seen:
            raise InputError(option, f"{path} is also the file of {seen[key]}")
        seen[key] = option
    for option, path in targets.items():
        if path is None:
            continue
        p = Path(path)
        if p.is_symlink():
            raise InputError(option, f"{path} is a symbolic link: give the file itself (it is replaced, not written through)")
        if p.is_dir():
            raise InputError(option, f"{path} is a directory, expected a file name")
        if p.exists() and not p.is_file():
            raise InputError(option, f"{path} is not a regular file (a device or a pipe): outputs replace their file")
        if not p.resolve().parent.is_dir():
            raise InputError(option, f"the folder of {path} does not exist")
        if not os.access(p.resolve().parent, os.W_OK):
            raise InputError(option, f"cannot write into the folder of {path}")


def write_all(outputs: dict):
    """Write {path: bytes} atomically: every file goes to a temporary name in its folder first
    and is renamed only when all of them were written; a file replaced before a later rename
    fails is restored."""
    temps, done = [], []
    umask = os.umask(0)
    os.umask(umask)
    try:
        for path, data in outputs.items():
            with held():  # an interrupt once the file exists but before it is recorded left it behind
                fd, tmp = tempfile.mkstemp(prefix=".trajopt-", dir=Path(path).resolve().parent)
                temps.append((tmp, path))
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.chmod(tmp, 0o666 & ~umask)
        for tmp, path in temps:
            backup = None
            if os.path.exists(path):
                backup = tmp + ".old"
                os.replace(path, backup)
            done.append((path, backup))  # recorded before the rename, so a failure restores it
            os.replace(tmp, path)
        for _, backup in done:
            if backup:
                os.unlink(backup)
    except BaseException:
        for path, backup in reversed(done):
            if backup and os.path.exists(backup):
                os.replace(backup, path)
            elif not backup and os.path.exists(path):
                os.unlink(path)
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise
