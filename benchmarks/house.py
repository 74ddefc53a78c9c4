"""The house's order: the imports of xar_pipeline/ that run upward or round in a cycle, the
longest functions, and the longest modules.

    .venv/bin/python benchmarks/house.py [--root xar_pipeline] [--top 10] [--max-lines 400]
                                         [--max-function 60]

Parses every module with ``ast`` (nothing is imported). Every import counts: those at module
level, those inside functions (lazy; they cannot break an import at load time, but they are
still dependencies) and those under ``if TYPE_CHECKING:`` (reported apart: they never run).

"Upward": the importer's layer (:data:`LAYERS`, top to bottom) is below the imported
module's. An import of a package's ``__init__`` from a module inside that package's folder
(its own package, or one above it whose ``__init__`` imports something) is reported too: the
``__init__`` imports the package's modules, so it is a cycle waiting to happen.

Function length: ``end_lineno - lineno + 1`` of every ``def`` (methods and nested functions
included, docstring included). Exits 0 whatever it finds: it reports, it does not judge.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

#: layer -> the modules in it, as prefixes of their dotted names under xar_pipeline ("" is the
#: package's own __init__). A module may import only from its own layer or below; the longest
#: matching prefix wins, so "studies" covers studies.keydoor.run.
LAYERS: dict[int, tuple[str, ...]] = {
    7: ("",),  # the package's __init__: the public names, handed on lazily from anywhere
    6: ("cli",),
    5: ("studies", "ask", "user_study", "sweep"),
    4: ("scenario", "run"),
    3: ("world",),  # the World protocol: what a world gives the pipeline, in the stages' types
    2: ("world_model", "user_model", "importance", "present", "evaluation"),
    1: ("envs", "views", "agents"),
    0: ("types", "errors", "config", "settings", "_files", "_version"),
}

PACKAGE = "xar_pipeline"


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    imported: str  # dotted module name (a package's __init__ is the package's name)
    line: int
    kind: str  # "module" (runs at import), "lazy" (inside a function), "type" (TYPE_CHECKING)


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def find_modules(root: Path) -> dict[str, Path]:
    return {module_name(p, root): p for p in sorted(root.rglob("*.py"))
            if ".venv" not in p.parts and "__pycache__" not in p.parts}


def is_package(name: str, modules: dict[str, Path]) -> bool:
    return name in modules and modules[name].name == "__init__.py"


def _is_type_checking(test: ast.expr) -> bool:
    return ((isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def _absolute(node: ast.ImportFrom, importer: str, is_init: bool) -> str:
    """The module an ``ImportFrom`` names, relative imports resolved."""
    if not node.level:
        return node.module or ""
    base = importer.split(".")
    base = base[:len(base) - node.level + (1 if is_init else 0)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> list[Import]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[Import] = []
    is_init = path.name == "__init__.py"

    def add(target: str, line: int, kind: str) -> None:
        if target == PACKAGE or target.startswith(PACKAGE + "."):
            found.append(Import(name, target, line, kind))

    def visit(node: ast.AST, kind: str) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                visit(child, "type")
            for child in node.orelse:
                visit(child, kind)
            return
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            kind = "type" if kind == "type" else "lazy"
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, kind)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node, name, is_init)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                # `from pkg import sub` imports the module pkg.sub; `from pkg import name`, pkg
                add(sub if sub in modules else base, node.lineno, kind)
        for child in ast.iter_child_nodes(node):
            visit(child, kind)

    visit(tree, "module")
    return list(dict.fromkeys(found))  # `from m import a, b`: one import of m


def layer_of(name: str) -> int | None:
    rest = name[len(PACKAGE) + 1:] if name != PACKAGE else ""
    best: tuple[int, int] | None = None  # (prefix length, layer)
    for layer, prefixes in LAYERS.items():
        for prefix in prefixes:
            if prefix == "" and rest == "":
                match = 0
            elif prefix and (rest == prefix or rest.startswith(prefix + ".")):
                match = len(prefix)
            else:
                continue
            if best is None or match > best[0]:
                best = (match, layer)
    return None if best is None else best[1]


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's components of more than one node (or a node importing itself), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def connect(v: str) -> None:
        # iterative, so that a long chain cannot exhaust Python's recursion
        work = [(v, iter(sorted(graph.get(v, ()))))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == node:
                            break
                    if len(component) > 1 or node in graph.get(node, ()):
                        components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return sorted(components)


def shortest_cycle(graph: dict[str, set[str]], members: list[str]) -> list[str]:
    """One shortest cycle through the component's first member, by breadth-first search."""
    start, inside = members[0], set(members)
    parents: dict[str, str | None] = {start: None}
    queue = [start]
    for node in queue:
        for child in sorted(graph.get(node, ())):
            if child == start:
                path = [node]
                while parents[path[-1]] is not None:
                    path.append(parents[path[-1]])
                return list(reversed(path)) + [start]
            if child in inside and child not in parents:
                parents[child] = node
                queue.append(child)
    return [start]


def short(name: str) -> str:
    return name[len(PACKAGE) + 1:] if name.startswith(PACKAGE + ".") else name


def package_of(name: str) -> str:
    """The first-level part a module belongs to: ``importance``, ``cli``, or ``(package)``."""
    rest = short(name) if name != PACKAGE else ""
    return rest.split(".")[0] if rest else "(package)"


def report_imports(imports: list[Import], modules: dict[str, Path]) -> None:
    upward = [i for i in imports if _upward(i)]
    print(f"== Upward imports ({sum(i.kind != 'type' for i in upward)} that run, "
          f"{sum(i.kind == 'type' for i in upward)} under TYPE_CHECKING)")
    for kind, title in (("module", "at module level"), ("lazy", "inside functions (lazy)"),
                        ("type", "under TYPE_CHECKING")):
        rows = [i for i in upward if i.kind == kind]
        print(f"-- {title}: {len(rows)}")
        for i in sorted(rows, key=lambda i: (i.importer, i.line)):
            print(f"  {short(i.importer)}:{i.line} (layer {layer_of(i.importer)}) -> "
                  f"{short(i.imported)} (layer {layer_of(i.imported)})")
    unlayered = sorted({n for i in imports for n in (i.importer, i.imported)
                        if layer_of(n) is None})
    if unlayered:
        print(f"-- modules in no layer (add them to LAYERS): {', '.join(map(short, unlayered))}")

    own = [i for i in imports if _into_own_package(i, modules)]
    print(f"\n== Imports of the __init__ of the importer's own package or one above it: {len(own)}")
    for i in sorted(own, key=lambda i: (i.importer, i.line)):
        which = ("its own package's __init__" if i.imported == i.importer.rsplit(".", 1)[0]
                 else "an enclosing package's __init__")
        print(f"  {short(i.importer)}:{i.line} imports {which} ({i.imported}; {i.kind})")

    for title, kinds in (("at import time (module-level imports)", {"module"}),
                         ("counting lazy imports too", {"module", "lazy"})):
        graph: dict[str, set[str]] = defaultdict(set)
        for i in imports:
            if i.kind in kinds and i.imported != i.importer:
                graph[i.importer].add(i.imported)
        components = strongly_connected(graph)
        print(f"\n== Import cycles between modules, {title}: {len(components)}")
        for component in components:
            cycle = shortest_cycle(graph, component)
            print(f"  {len(component)} modules: {', '.join(map(short, component))}")
            print(f"    e.g. {' -> '.join(map(short, cycle))}")
        packages: dict[str, set[str]] = defaultdict(set)
        for importer, targets in graph.items():
            for target in targets:
                if package_of(importer) != package_of(target):
                    packages[package_of(importer)].add(package_of(target))
        components = strongly_connected(packages)
        print(f"-- cycles between packages, {title}: {len(components)}")
        for component in components:
            print(f"  {', '.join(component)}; e.g. {' -> '.join(shortest_cycle(packages, component))}")
            for a in component:
                for i in sorted(imports, key=lambda i: (i.importer, i.line)):
                    if (i.kind in kinds and package_of(i.importer) == a
                            and package_of(i.imported) in component
                            and package_of(i.imported) != a):
                        print(f"    {short(i.importer)}:{i.line} -> {short(i.imported)}")


def _upward(i: Import) -> bool:
    low, high = layer_of(i.importer), layer_of(i.imported)
    return low is not None and high is not None and high > low


def _into_own_package(i: Import, modules: dict[str, Path]) -> bool:
    """``i`` imports the __init__ of a package whose folder holds the importer (the top-level
    package and enclosing __init__s that import nothing are left out)."""
    if not is_package(i.imported, modules) or i.imported == i.importer:
        return False
    if not i.importer.startswith(i.imported + "."):
        return False
    if i.imported == i.importer.rsplit(".", 1)[0]:
        return True
    tree = ast.parse(modules[i.imported].read_text(encoding="utf-8"))
    return any(isinstance(n, (ast.Import, ast.ImportFrom)) for n in ast.walk(tree))


def functions(path: Path) -> list[tuple[int, str, int, int]]:
    """(length, qualified name, first line, last line) of every def in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                found.append((child.end_lineno - child.lineno + 1, name, child.lineno,
                              child.end_lineno))
                visit(child, f"{name}.<locals>.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def report_sizes(modules: dict[str, Path], root: Path, top: int, max_lines: int,
                 max_function: int) -> None:
    rows = [(length, name, path, first, last) for path in modules.values()
            for length, name, first, last in functions(path)]
    rows.sort(key=lambda r: (-r[0], str(r[2]), r[3]))
    print(f"\n== The {top} longest functions")
    for length, name, path, first, last in rows[:top]:
        print(f"  {length:4d} lines  {name}  {path.relative_to(root.parent)}:{first}-{last}")
    over = [r for r in rows if r[0] > max_function]
    print(f"-- functions over {max_function} lines: {len(over)}")
    for length, name, path, first, last in over:
        print(f"  {length:4d} lines  {name}  {path.relative_to(root.parent)}:{first}-{last}")
    sizes = sorted(((len(p.read_text(encoding="utf-8").splitlines()), p)
                    for p in modules.values()), key=lambda r: (-r[0], str(r[1])))
    long = [(n, p) for n, p in sizes if n > max_lines]
    print(f"\n== Modules over {max_lines} lines: {len(long)}")
    for n, p in long:
        print(f"  {n:5d} lines  {p.relative_to(root.parent)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path,
                        default=Path(__file__).resolve().parent.parent / PACKAGE)
    parser.add_argument("--top", type=int, default=10)
    parser.add_argument("--max-lines", type=int, default=400)
    parser.add_argument("--max-function", type=int, default=60)
    args = parser.parse_args(argv)
    root = args.root.resolve()
    modules = find_modules(root)
    imports = [i for name, path in modules.items() for i in imports_of(name, path, modules)]
    print(f"{len(modules)} modules, {len(imports)} imports within {PACKAGE}\n")
    report_imports(imports, modules)
    report_sizes(modules, root, args.top, args.max_lines, args.max_function)
    return 0


if __name__ == "__main__":
    sys.exit(main())
