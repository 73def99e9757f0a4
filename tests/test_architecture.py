"""The package's layers: every import points down the layer list, and no module imports itself
back through others (no cycles, function-level imports included)."""

from __future__ import annotations

import ast
from pathlib import Path

import fault_tolerance

PACKAGE = Path(fault_tolerance.__file__).parent

#: The layers, lowest first. A module may import modules of its own top-level package and of
#: lower layers; within one layer, the packages of a line are independent of each other.
LAYERS: list[tuple[str, ...]] = [
    ("_version", "errors"),
    ("core",),  # numerics, subsets, minors, rho, reports, theory: numpy only
    ("batch", "sampling"),  # the batch kernel on Jacobians; joint boxes, Sobol points, seeds
    ("robot",),  # Mechanism, chain, loaders, kinematics, the kernel on a mechanism
    ("io", "engine", "optimize"),  # infrastructure
    ("failures",),
    ("configsearch", "design"),
    ("manifolds",),
    ("mapping", "workspaces", "paths"),  # workspaces: the failure-tolerant workspace (ft.ftw)
    ("ranking", "comparison"),
    ("plots", "viewer"),
    ("cli",),
    ("__main__",),
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in its body)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in modules]
                # `from pkg import submodule` imports the submodule (pkg is its parent)
                targets = subs if len(subs) == len(node.names) else [mod, *subs]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                # a module's own parent packages are initialized before it in any case
                if t in modules and t != name and not name.startswith(t + "."):
                    deps.add(t)
        graph[name] = deps
    return graph


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_top_level_module_is_in_a_layer():
    names = {_top(_module_name(p)) for p in PACKAGE.rglob("*.py")} - {""}
    assert names <= set(RANK), f"not in a layer: {sorted(names - set(RANK))}"
    flat = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__"))
    assert flat == ["_version", "errors"], f"flat modules at the top: {flat}"


def test_imports_point_down_the_layers():
    bad = []
    for mod, deps in _imports().items():
        top = _top(mod)
        if not top:  # the package root re-exports the public API
            continue
        for dep in deps:
            t = _top(dep)
            if not t:
                bad.append(f"{mod} -> {dep} (the package root)")
            elif t != top and RANK[t] >= RANK[top]:
                bad.append(f"{mod} (layer {RANK[top]}) -> {dep} (layer {RANK[t]})")
    assert not bad, "imports against the layers:\n" + "\n".join(sorted(bad))


def test_no_import_cycles():
    graph = _imports()
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


#: Most lines of code of one function: from its ``def`` to its last line, the docstring left
#: out (the docstrings keep the maths, units and shapes of every argument, so the keyword
#: layers such as ``ft.map`` read long but do little).
MAX_FUNCTION_LINES = 60
#: Functions allowed past it, each with its reason.
LONG_FUNCTIONS: set[str] = set()


def _function_lengths(root: Path = PACKAGE) -> dict[str, int]:
    """``path:Class.function`` -> lines of code (docstring excluded) of every function."""
    out: dict[str, int] = {}

    def walk(node: ast.AST, path: str, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                walk(child, path, f"{prefix}{child.name}.")
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = child.end_lineno - child.lineno + 1
                doc = child.body[0]
                if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and (
                        isinstance(doc.value.value, str)):
                    lines -= doc.end_lineno - doc.lineno + 1
                out[f"{path}:{prefix}{child.name}"] = lines
                walk(child, path, f"{prefix}{child.name}.")

    for p in sorted(root.rglob("*.py")):
        walk(ast.parse(p.read_text(encoding="utf-8")), p.relative_to(root).as_posix(), "")
    return out


def test_no_function_is_longer_than_the_limit():
    lengths = _function_lengths()
    long = {name: n for name, n in lengths.items() if n > MAX_FUNCTION_LINES}
    new = sorted(f"{name}: {n} lines" for name, n in long.items() if name not in LONG_FUNCTIONS)
    assert not new, (f"functions over {MAX_FUNCTION_LINES} lines of code (split them into "
                     "steps):\n" + "\n".join(new))
    gone = sorted(LONG_FUNCTIONS - set(long))
    assert not gone, f"no longer long (drop them from LONG_FUNCTIONS): {gone}"


def test_the_length_count_leaves_out_the_docstring_only(tmp_path):
    body = "\n".join(f"        x{i} = {i}" for i in range(5))
    (tmp_path / "m.py").write_text(
        'class A:\n    def f(self):\n        """One.\n\n        Two.\n        """\n'
        f"{body}\n\n\ndef g():\n    return 1  # a string is not a docstring here\n"
        '    "tail"\n')
    assert _function_lengths(tmp_path) == {"m.py:A.f": 6, "m.py:g": 3}
