"""Layering of ros_fdsmc: pure cores without rclpy, no import cycles, no upward imports, sizes.

The order (lower layers never import higher ones; a package may import itself and anything
below):

    errors, ros_fdsmc (root)  <  core  <  fractional  <  control  <  sim
    <  {analysis, bag, atlas}  <  protocol  <  nodes  <  {launch, testhosts}  <  {cli, bench}
    <  __main__

``protocol`` is the graph protocol without rclpy (topology, lockstep, record rows, status
files, assembly, DDS profile, the part watch's rule); ``nodes`` is the rclpy code, and the only
package that imports rclpy.

Within the two sibling groups the existing direction is fixed too: ``bag`` < ``analysis``,
``atlas`` (``analyze BAG`` reads bags, bags never compute metrics) and ``bench`` < ``cli``
(``ros-fdsmc bench`` is the command line of the bench modules).

The import graph is built from the source with :mod:`ast`, so lazy imports inside functions
count as much as top-level ones.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PURE = ["ros_fdsmc.core.robot", "ros_fdsmc.core.integrator", "ros_fdsmc.core.delay",
        "ros_fdsmc.sim", "ros_fdsmc.sim.batch", "ros_fdsmc.sim.controllers",
        "ros_fdsmc.analysis", "ros_fdsmc.fractional", "ros_fdsmc.cli", "ros_fdsmc.protocol",
        *(f"ros_fdsmc.protocol.{p.stem}" for p in sorted(
            (Path(__file__).resolve().parents[1] / "ros_fdsmc" / "protocol").glob("[!_]*.py")))]

ROOT = Path(__file__).resolve().parents[1] / "ros_fdsmc"
LAYERS: dict[str, float] = {
    "errors": 0, "": 0, "lifeline": -1,
    "core": 1, "fractional": 2, "control": 3, "sim": 4,
    "bag": 5, "analysis": 5.5, "atlas": 5.5,
    "protocol": 5.8, "nodes": 6, "launch": 7, "testhosts": 7,
    "bench": 8, "cli": 8.5, "__main__": 9,
}
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80


def test_cores_import_without_rclpy():
    """Import every pure module with rclpy made unimportable (sys.modules['rclpy'] = None)."""
    code = ("import sys, importlib; sys.modules['rclpy'] = None\n"
            f"for m in {PURE!r}: importlib.import_module(m)\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Project modules ``name`` imports anywhere in its source (top level or lazily)."""
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # `from pkg import mod` imports the module pkg.mod when there is one
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod
                       for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:  # `import ros_fdsmc.x.y` of a name inside a module
                t = t.rpartition(".")[0]
            if t.split(".")[0] == "ros_fdsmc" and t != name:
                out.add(t)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, p, known) for m, p in mods.items()}


def _layer(module: str) -> tuple[str, float]:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    if top not in LAYERS:
        pytest.fail(f"{module}: package {top!r} has no layer in tests/test_layering.py LAYERS")
    return top, LAYERS[top]


def test_import_graph_is_layered():
    """Every import of a ros_fdsmc module goes to its own package or a lower layer."""
    bad = []
    for mod, deps in _graph().items():
        top, level = _layer(mod)
        for dep in deps:
            dtop, dlevel = _layer(dep)
            if dtop != top and dlevel >= level:
                bad.append(f"{mod} ({top}, layer {level}) imports {dep} ({dtop}, layer {dlevel})")
    assert not bad, "imports against the layer order:\n" + "\n".join(sorted(bad))


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of modules (first == last), or None (iterative DFS)."""
    state: dict[str, int] = {}
    for start in sorted(graph):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(sorted(graph.get(nxt, ())))))
                path.append(nxt)
    return None


def test_cycle_finder_finds_a_cycle():
    """The checker itself: a hand-made graph with a -> b -> c -> a is reported, a DAG is not."""
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_lazy_imports_are_seen(tmp_path):
    """An import inside a function body is an edge of the graph (the old factory <-> reference
    circle was such a lazy import)."""
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from ros_fdsmc.sim.oracle import simulate\n")
    assert _imports("ros_fdsmc.control.m", src, set(_modules())) == {"ros_fdsmc.sim.oracle"}


def test_no_import_cycles():
    """The module import graph of ros_fdsmc (lazy imports included) has no cycle."""
    cycle = _find_cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def _code_lines(lines: list[str], first: int, last: int, skip: set[int]) -> int:
    """Non-blank, non-comment lines in [first, last] (1-based) outside ``skip``."""
    return sum(1 for i in range(first, last + 1) if i not in skip
               and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#"))


def _long_functions(path: Path) -> list[str]:
    text = path.read_text()
    lines = text.splitlines()
    out = []
    for node in ast.walk(ast.parse(text, str(path))):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        skip: set[int] = set()
        body = node.body
        if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            skip = set(range(body[0].lineno, body[0].end_lineno + 1))
        n = _code_lines(lines, node.lineno, node.end_lineno, skip)
        if n > MAX_FUNCTION_LINES:
            where = path.relative_to(ROOT.parent) if path.is_relative_to(ROOT.parent) else path
            out.append(f"{where}:{node.lineno} {node.name}: {n} lines")
    return out


def test_function_counter_excludes_docstring(tmp_path):
    """The size checker: 81 code lines fail, 80 code lines under a long docstring pass."""
    doc = '    """' + "\n" * 30 + '    """\n'
    ok = tmp_path / "ok.py"
    ok.write_text("def f():\n" + doc + "    x = 1\n" * 79 + "    # comment\n\n")
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n" + "    x = 1\n" * 80)
    assert _long_functions(ok) == []
    assert len(_long_functions(bad)) == 1


def test_modules_are_small():
    """No module under ros_fdsmc/ has more than 450 lines (MAX_MODULE_LINES)."""
    big = [f"{p.relative_to(ROOT.parent)}: {n} lines" for p in sorted(ROOT.rglob("*.py"))
           if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES]
    assert not big, f"modules over {MAX_MODULE_LINES} lines:\n" + "\n".join(big)


def test_functions_are_short():
    """No function under ros_fdsmc/ has more than 80 lines of code (docstring,
    blank and comment-only lines excluded)."""
    long = [s for p in sorted(ROOT.rglob("*.py")) for s in _long_functions(p)]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_every_project_import_names_a_module():
    """Every ``from ros_fdsmc.X import ...`` / ``import ros_fdsmc.X`` in the package, the tests
    and the launch scripts (lazy ones included) names a module or package that exists: a
    module moved in a restructure leaves no stale import behind in a path no test runs."""
    known = set(_modules())
    top = ROOT.parent
    stale = []
    for path in sorted([*ROOT.rglob("*.py"), *(top / "tests").rglob("*.py"),
                        *(top / "launch_scripts").rglob("*.py")]):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for mod in names:
                if mod.split(".")[0] == "ros_fdsmc" and mod not in known:
                    stale.append(f"{path.relative_to(top)}:{node.lineno} {mod}")
    assert not stale, "imports of modules that do not exist:\n" + "\n".join(stale)


#: A tracker reference: ``issue 12``, ``Issue #12``, ``issue_12``, a bare ``#12``, or a test
#: named after an issue; an upstream project's ``owner/repo#N`` and counted things
#: (``chunk #3``, ``message #21``) are not tracker references.
TRACKER_REF = re.compile(r"(?<![a-z])issues?[\s_]*#?\s*\d+"
                         r"|(?<![\w/#])(?<!chunk )(?<!message )#\d+\b"
                         r"|\bdef test_\w*issue", re.IGNORECASE)


def _tracker_refs(path: Path) -> list[str]:
    return [f"{path}:{i}: {line.strip()}"
            for i, line in enumerate(path.read_text().splitlines(), 1)
            if TRACKER_REF.search(line)]


def test_tracker_reference_finder(tmp_path):
    """The checker itself: issue numbers in a docstring, a comment and a test name are found;
    counted things and an upstream ``owner/repo#N`` are not."""
    bad = tmp_path / "bad.py"
    bad.write_text('"""The study (issue 14)."""\n# see #12\ndef test_issue_figure():\n'
                   '    """Issue #10 measured it."""\n')
    ok = tmp_path / "ok.py"
    ok.write_text('"""bag.mcap chunk #3; message #21; ros2/rclpy#575; issued 3 times."""\n'
                  'x = "#ff0000"\n')
    assert len(_tracker_refs(bad)) == 4
    assert _tracker_refs(ok) == []


def test_no_tracker_numbers_in_code_tests_or_docs():
    """No module, test name, docstring or comment under ros_fdsmc/ or tests/, and no page of
    docs/ or README.md, cites a tracker number: they say what is, not which ticket asked."""
    top = ROOT.parent
    found = [s for p in sorted([*ROOT.rglob("*.py"), *(top / "tests").rglob("*.py"),
                                *(top / "docs").rglob("*.md"), top / "README.md"])
             if p.name != "test_layering.py" for s in _tracker_refs(p)]
    assert not found, "tracker references:\n" + "\n".join(found)


def test_module_basenames_are_unique():
    """No module basename (``__init__.py`` excepted) appears in two packages of ros_fdsmc/:
    a file's name alone says which module it is."""
    seen: dict[str, list[str]] = {}
    for p in sorted(ROOT.rglob("*.py")):
        if p.name != "__init__.py":
            seen.setdefault(p.name, []).append(str(p.relative_to(ROOT.parent)))
    repeated = [f"{name}: {', '.join(paths)}" for name, paths in seen.items() if len(paths) > 1]
    assert not repeated, "module basenames used twice:\n" + "\n".join(repeated)


#: Top-level packages of the ROS 2 client library and its generated messages.
ROS_CLIENT = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "rcl_interfaces", "std_msgs",
              "sensor_msgs", "rosgraph_msgs", "builtin_interfaces", "unique_identifier_msgs",
              "type_description_interfaces", "service_msgs", "lifecycle_msgs", "action_msgs"}


def _ros_client_imports(path: Path) -> list[str]:
    """Lines of ``path`` that import rclpy or a ROS message package (lazily too)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module or ""]
        else:
            continue
        if any(n.split(".")[0] in ROS_CLIENT for n in names):
            out.append(f"{path.relative_to(ROOT.parent)}:{node.lineno} {', '.join(names)}")
    return out


def test_rclpy_only_under_nodes():
    """rclpy and the ROS message packages are imported (at top level or inside a function)
    only by modules of ros_fdsmc/nodes/; the command line, the bench and the launcher call
    into nodes/ for anything that needs a ROS context."""
    nodes = ROOT / "nodes"
    found = [s for p in sorted(ROOT.rglob("*.py")) if not p.is_relative_to(nodes)
             for s in _ros_client_imports(p)]
    assert not found, "rclpy imported outside ros_fdsmc/nodes/:\n" + "\n".join(found)


def test_nodes_hold_only_rclpy_code():
    """Every module of ros_fdsmc/nodes/ uses rclpy, directly or through another module of
    nodes/ (the rclpy-free graph protocol lives in ros_fdsmc/protocol/). The one exception is
    the wall-clock tick thread (``wall_scheduler``): plain threads, run only inside a node
    process by :mod:`ros_fdsmc.nodes.wall_ticker`."""
    graph = _graph()
    rclpy_free = {"ros_fdsmc.nodes", "ros_fdsmc.nodes.wall_scheduler"}
    bad = []
    for path in sorted((ROOT / "nodes").glob("*.py")):
        mod = _module_name(path)
        uses_nodes = any(d.startswith("ros_fdsmc.nodes.") for d in graph[mod])
        if mod not in rclpy_free and not _ros_client_imports(path) and not uses_nodes:
            bad.append(mod)
    assert not bad, "rclpy-free modules in nodes/ (move them to protocol/):\n" + "\n".join(bad)


def _declared_all(path: Path) -> list[str] | None:
    """The names of ``__all__ = [...]`` (or a tuple) at the top level of ``path``; None if none."""
    for node in ast.parse(path.read_text(), str(path)).body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return [ast.literal_eval(e) for e in node.value.elts]
    return None


def test_every_package_states_its_public_api():
    """Every package's ``__init__.py`` under ros_fdsmc/ has an ``__all__``, and each name in it
    is bound there (defined, imported or lazily provided by a module ``__getattr__``) or is a
    submodule of the package."""
    bad = []
    for init in sorted(ROOT.rglob("__init__.py")):
        names = _declared_all(init)
        where = init.relative_to(ROOT.parent)
        if names is None:
            bad.append(f"{where}: no __all__")
            continue
        tree = ast.parse(init.read_text(), str(init))
        bound: set[str] = set()
        lazy = any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body)
        for n in ast.walk(tree):
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)):
                bound.add(n.name)
            elif isinstance(n, ast.Assign):
                bound |= {t.id for t in n.targets if isinstance(t, ast.Name)}
            elif isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name):
                bound.add(n.target.id)
            elif isinstance(n, (ast.Import, ast.ImportFrom)):
                bound |= {(a.asname or a.name).split(".")[0] for a in n.names}
        for name in names:
            sub = init.parent / name
            if name not in bound and not sub.with_suffix(".py").exists() \
                    and not (sub / "__init__.py").exists() and not lazy:
                bad.append(f"{where}: __all__ names {name!r}, which it does not provide")
    assert not bad, "packages without a stated public API:\n" + "\n".join(bad)


def _layout_table() -> list[tuple[list[str], str]]:
    """README's "What is here" table: (paths of the first cell, the second cell) per row."""
    text = (ROOT.parent / "README.md").read_text()
    section = text.split("## What is here", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 2 and "`" in cells[0]:
            rows.append((re.findall(r"`([^`]+)`", cells[0]), cells[1]))
    return rows


def test_readme_layout_table_matches_the_tree():
    """Every package directory of ros_fdsmc/ has a row in README's "What is here" table, every
    path of the table's first column exists, and every file a row names (``name.py`` or
    ``dir/`` in backticks) exists under that row's path (or the repository root)."""
    top = ROOT.parent
    rows = _layout_table()
    listed = {p for paths, _ in rows for p in paths}
    packages = {f"ros_fdsmc/{d.name}/" for d in ROOT.iterdir() if (d / "__init__.py").exists()}
    problems = [f"package {p} has no row" for p in sorted(packages - listed)]
    for paths, what in rows:
        problems += [f"{p}: no such path" for p in paths if not (top / p).exists()]
        for name in re.findall(r"`([\w./-]+(?:\.py|\.xml|/))`", what):
            if not any((top / base / name).exists() for base in [*paths, ""]):
                problems.append(f"row {paths[0]}: {name} does not exist")
    assert rows and not problems, "README layout table:\n" + "\n".join(problems)
