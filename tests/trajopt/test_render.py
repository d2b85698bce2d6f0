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


def test_stale_bytecode_follows_the_loaders_rule(tmp_path):
    """The summary's word on the cold command counts a module as Python's loader would: no
    bytecode, or bytecode whose header does not hold the source's mtime and size, is stale
    (a source restored with an older mtime too, which the bytecode's own mtime would miss);
    compiled, it is current; hash-based bytecode is checked against the source's hash; a
    module of another package is not counted."""
    import importlib.util
    import os
    import py_compile

    from trajopt.io.render import _bytecode_current, _stale_bytecode

    sources = [tmp_path / "trajopt" / "a.py", tmp_path / "search" / "deep" / "b.py", tmp_path / "other" / "c.py"]
    for path in sources:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("x = 1\n")
    assert _stale_bytecode(tmp_path) == (2, 2)

    def compile_(path, mode=py_compile.PycInvalidationMode.TIMESTAMP):
        py_compile.compile(str(path), cfile=importlib.util.cache_from_source(str(path)), doraise=True,
                           invalidation_mode=mode)

    for path in sources[:2]:
        compile_(path)
    assert _stale_bytecode(tmp_path) == (0, 2)
    a = sources[0]
    earlier = os.stat(a).st_mtime - 100
    os.utime(a, (earlier, earlier))  # restored with an older mtime: its bytecode is newer, yet stale
    assert not _bytecode_current(a) and _stale_bytecode(tmp_path) == (1, 2)
    compile_(a)
    a.write_text("x = 22\n")  # edited: another size
    os.utime(a, (earlier, earlier))
    assert not _bytecode_current(a)
    compile_(a, py_compile.PycInvalidationMode.CHECKED_HASH)
    assert _bytecode_current(a)
    a.write_text("x = 33\n")  # the same size, another hash
    assert not _bytecode_current(a)
    compile_(a, py_compile.PycInvalidationMode.UNCHECKED_HASH)
    a.write_text("x = 44\n")
    assert _bytecode_current(a)  # unchecked: Python loads it whatever the source
