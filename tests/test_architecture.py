"""The house rules, checked on the source: no import cycle among the project's modules, every
import allowed by the "may import" table of the README (the same table as docs/design.md),
imports inside functions only where they keep a heavy library out of ``import search`` /
``import trajopt``, and both stay light."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("constraints", "search", "trajopt")
#: libraries worth keeping out of ``import search`` / ``import trajopt`` (import time, memory)
#: submodules heavy on their own, beyond their package (scipy.stats alone adds 0.3 s to an import,
#: scipy.interpolate 0.13 s with the scipy.optimize it loads)
HEAVY_SUBMODULES = {"scipy.stats", "scipy.interpolate"}
HEAVY = {"numba", "scipy", "toppra", "casadi", "cvxpy", "qpsolvers", "clarabel", "osqp", "piqp", "matplotlib", "mpl_toolkits",
         "ompl", "dask", "distributed", "tqdm", "shapely", "pyproj", "imageio", "plotly"} | HEAVY_SUBMODULES


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


class _Import:
    """One import statement: the module it names (resolved), the names it takes, where it is."""

    def __init__(self, module: str, names: list[str], line: int, in_function: bool):
        self.module, self.names, self.line, self.in_function = module, names, line, in_function

    def targets(self) -> list[str]:
        """The project modules (or the top-level library) this import loads."""
        if self.module.split(".")[0] not in PACKAGES:
            named = [self.module] + [f"{self.module}.{n}" for n in self.names]
            return [self.module.split(".")[0]] + [m for m in named if m in HEAVY_SUBMODULES]
        subs = [f"{self.module}.{n}" for n in self.names if f"{self.module}.{n}" in MODULES]
        return subs if subs and len(subs) == len(self.names) else [self.module] + subs


def _imports(name: str, path: Path) -> list[_Import]:
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                found.extend(_Import(a.name, [], child.lineno, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - (child.level - 1)]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module
                if module != "__future__":
                    found.append(_Import(module, [a.name for a in child.names], child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return found


IMPORTS = {name: _imports(name, path) for name, path in MODULES.items()}


def _graph(include_functions: bool = True) -> dict[str, set[str]]:
    graph = {name: set() for name in MODULES}
    for name, imps in IMPORTS.items():
        for imp in imps:
            if imp.in_function and not include_functions:
                continue
            for t in imp.targets():
                graph[name] |= {m for m in _with_parents(t) if m in MODULES and not _is_ancestor(m, name)}
    return graph


def _with_parents(module: str) -> list[str]:
    """a.b.c -> [a.b.c, a.b, a]: importing a module runs its packages' __init__ first."""
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(len(parts), 0, -1)]


def _is_ancestor(package: str, module: str) -> bool:
    """package is module itself or one of its packages (already being imported when it runs)."""
    return module == package or module.startswith(package + ".")


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def connect(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def _may_import(text: str) -> dict[str, tuple[set[str], set[str]]]:
    """package -> (may import, only lazily) from a markdown table with a "may import" column."""
    rows = [line for line in text.splitlines() if line.startswith("|")]
    header = next(i for i, line in enumerate(rows) if "may import" in line)
    cols = [c.strip() for c in rows[header].strip("|").split("|")]
    k = cols.index("may import")
    table = {}
    for line in rows[header + 2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        pkg = re.fullmatch(r"`(\w+)/`", cells[0])
        if not pkg or pkg.group(1) not in PACKAGES:
            continue
        allowed, lazy = set(), set()
        for item in cells[k].split(","):
            word = re.search(r"[A-Za-z_]\w*", item)
            if word:
                allowed.add(word.group(0))
                if "lazily" in item:
                    lazy.add(word.group(0))
        table[pkg.group(1)] = (allowed, lazy)
    return table


README_TABLE = _may_import((ROOT / "README.md").read_text())


def test_no_import_cycle_among_the_projects_modules():
    assert _cycles(_graph()) == []


def test_the_cycle_check_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_may_import_table_is_the_same_in_readme_and_design():
    assert set(README_TABLE) == set(PACKAGES)
    assert _may_import((ROOT / "docs" / "design.md").read_text()) == README_TABLE


def test_every_import_is_allowed_by_the_may_import_table():
    stdlib = set(sys.stdlib_module_names)
    bad = []
    for name, imps in IMPORTS.items():
        pkg = name.split(".")[0]
        allowed, lazy = README_TABLE[pkg]
        for imp in imps:
            top = imp.module.split(".")[0]
            if top == pkg or top in stdlib:
                continue
            if top not in allowed:
                bad.append(f"{name}:{imp.line} imports {imp.module} ({pkg}/ may import {', '.join(sorted(allowed))})")
            elif top in lazy and not imp.in_function:
                bad.append(f"{name}:{imp.line} imports {imp.module} at the top ({top} only lazily)")
    assert bad == []


def _closure(module: str) -> set[str]:
    """Everything importing ``module`` loads at its top level (project modules and libraries)."""
    seen, todo = set(), [module]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        if m in MODULES:
            for imp in IMPORTS[m]:
                if not imp.in_function:
                    todo.extend(imp.targets())
            parent = m.rpartition(".")[0]
            if parent:
                todo.append(parent)  # importing a.b runs a/__init__ first
    return seen


def test_imports_inside_functions_only_keep_a_heavy_library_out():
    bad = []
    for name, imps in IMPORTS.items():
        already = _closure(name)
        for imp in imps:
            if not imp.in_function:
                continue
            loads = set().union(*(_closure(t) for t in imp.targets()))
            if not (loads - already) & HEAVY:
                bad.append(f"{name}:{imp.line} imports {imp.module} inside a function, which keeps nothing heavy out "
                           "of the module: move it to the top")
    assert bad == []


@pytest.mark.parametrize("package", ["search", "trajopt", "constraints"])
def test_importing_a_package_stays_light(package):
    code = f"import sys, {package}; print(sorted(m for m in {sorted(HEAVY)!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_the_command_line_starts_without_the_evaluations_libraries():
    # `trajopt solve` should not pay for `trajopt evaluate`: scipy.stats, Dask, tqdm, matplotlib
    code = ("import sys, trajopt.io.cli; print(sorted(m for m in ['scipy.stats', 'dask', 'distributed', 'tqdm', "
            "'matplotlib'] if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"



def test_the_default_qp_loads_no_other_backend():
    # PIQP is called directly: qpsolvers, which imports every backend it knows (0.17-0.19 s of
    # the cold command), is loaded only where a backend goes through it
    code = ("import sys\nfrom trajopt.optim.qp import qp\n"
            "traj, res = qp([[0, 0, 1], [5, 0, 1], [5, 5, 2]], [2.0, 2.0])\n"
            "print(res.solver, sorted(m for m in ['qpsolvers', 'clarabel', 'osqp', 'scs', 'highspy', 'cvxpy'] "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split(None, 1) == ["piqp", "[]\n"]


def test_no_module_defines_a_name_twice():
    # a second top-level def of a name silently replaces the first: a compiled kernel's Python
    # body once took its wrapper's name, and the corridors ran the uncompiled loop (16 -> 29 ms)
    twice = []
    for path in sorted(ROOT.glob("*/**/*.py")):
        if path.parts[len(ROOT.parts)] not in ("constraints", "search", "trajopt"):
            continue
        seen = set()
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if node.name in seen:
                    twice.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
                seen.add(node.name)
    assert twice == []


def test_the_mission_is_planned_without_scipy_ndimage():
    # scipy.ndimage's import builds its array-API wrappers from every function's docstring, 0.15-0.17
    # s of the command line's start: the field's transforms and the time map's spread are ours
    code = ("import sys\nfrom trajopt.io.task import read_task, solve\n"
            "solve(read_task('examples/delivery.json'))\n"
            "print(sorted(m for m in ['scipy.ndimage', 'scipy.special'] if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
