"""``python -m trajopt.solve task.json [-o trajectory.json] [--csv trajectory.csv] [--plot
figure.png] [--dt 0.05]``: the same as ``trajopt solve``. ``main(argv) -> int`` returns the
exit status; the work is in :mod:`trajopt.io`."""

from .io.cli import solve_console, solve_main as main
from .io.task import Solution, parse_task, read_task, solve

__all__ = ["main", "solve", "read_task", "parse_task", "Solution"]

if __name__ == "__main__":
    solve_console()
