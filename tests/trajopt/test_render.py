"""The world figures of `make run` (the mission's are tested in test_mission.py); and the import
rules of docs/design.md."""

import subprocess
import sys

from trajopt.io.render import main


def test_render_worlds_writes_every_figure(tmp_path):
    assert main(["worlds", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    for world in ("warehouse", "city", "delivery"):
        for view in ("3d", "top"):
            assert f"{world}_{view}.png" in names
            assert (tmp_path / f"{world}_{view}.png").stat().st_size > 10_000
    assert "delivery_exit_3d.png" in names
    assert "trajopt render worlds" in (tmp_path / "README.md").read_text()


def _modules_after(statement):
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_imports_stay_light():
    heavy = {"numba", "matplotlib", "casadi", "cvxpy", "toppra", "osqp", "qpsolvers", "trajopt"}
    assert not heavy & _modules_after("import search")
    assert not {"numba", "matplotlib", "casadi", "cvxpy", "toppra", "osqp", "qpsolvers", "trajopt"} & _modules_after("import constraints")
    assert not {"matplotlib", "casadi", "cvxpy", "toppra", "numba"} & _modules_after("import trajopt, trajopt.worlds, trajopt.metrics")


def test_stale_bytecode_counts_the_modules_a_start_would_compile(tmp_path):
    """The summary's word on the cold command: a module with no bytecode, or with bytecode
    older than its source, counts; once compiled it does not; a module of another package is
    not looked at."""
    import importlib.util
    import os
    import py_compile

    from trajopt.io.render import _stale_bytecode

    sources = [tmp_path / "trajopt" / "a.py", tmp_path / "search" / "deep" / "b.py", tmp_path / "other" / "c.py"]
    for path in sources:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("x = 1\n")
    assert _stale_bytecode(tmp_path) == 2
    for path in sources[:2]:
        py_compile.compile(str(path), cfile=importlib.util.cache_from_source(str(path)), doraise=True)
    assert _stale_bytecode(tmp_path) == 0
    later = os.stat(sources[0]).st_mtime + 10
    os.utime(sources[0], (later, later))  # the source edited after its bytecode was written
    assert _stale_bytecode(tmp_path) == 1
