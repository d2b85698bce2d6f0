"""The exit statuses of the command line, by error class, and the argument parser that
answers a bad argument with one line and exit 2 (shared by every subcommand)."""

from __future__ import annotations

import argparse
import errno

from constraints import InfeasibleError, InputError

__all__ = ["EXIT_OK", "EXIT_INTERNAL", "EXIT_INPUT", "EXIT_INFEASIBLE", "EXIT_CODES", "exit_code", "Parser", "parse"]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3

#: error class -> exit status, the first match wins (an UnreachablePointError is infeasible; a
#: task that runs out of memory asked for too much: an input error, its message says so)
EXIT_CODES = ((InfeasibleError, EXIT_INFEASIBLE), (InputError, EXIT_INPUT), (MemoryError, EXIT_INPUT))


#: what the system says of a path that cannot be used (too long, missing, not allowed, a file
#: where a folder should be, a full disk): the input's or the machine's problem, not a bug
FILE_ERRNOS = {errno.ENAMETOOLONG, errno.ENOENT, errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EISDIR, errno.ELOOP,
               errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EEXIST, errno.EINVAL, errno.EXDEV}


def exit_code(exc: BaseException) -> int:
    """The exit status of an error, by its class (an OSError about a path: bad input)."""
    for cls, code in EXIT_CODES:
        if isinstance(exc, cls):
            return code
    if isinstance(exc, OSError) and exc.errno in FILE_ERRNOS:
        return EXIT_INPUT
    return EXIT_INTERNAL


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other input error
        self.exit(EXIT_INPUT, f"error: {message} (see --help)\n")


def parse(parser: argparse.ArgumentParser, argv):
    """(args, None), or (None, the exit status) where argparse would exit (--help: 0, a bad
    argument: 2 with one line on standard error)."""
    try:
        return parser.parse_args(argv), None
    except SystemExit as done:
        return None, done.code if isinstance(done.code, int) else (0 if done.code is None else EXIT_INPUT)
