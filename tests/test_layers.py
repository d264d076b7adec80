"""The package's imports run one way: no module reaches back, at import or inside a function,
into a module that imports it, directly or through others."""

import ast
from pathlib import Path

import hopper_sim

PACKAGE = Path(hopper_sim.__file__).resolve().parent


def _modules(package=PACKAGE) -> dict:
    """{dotted module name: path} of every module of the package."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = ("hopper_sim",) + path.relative_to(package).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph(package=PACKAGE) -> dict:
    """{module: {module it imports: [line, ...]}} among the package's modules, counting every
    import statement: at module level, inside functions and under ``if TYPE_CHECKING``."""
    modules = _modules(package)

    def known(name):
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for name, path in modules.items():
        base = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = graph.setdefault(name, {})
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mod = node.module or ""
                if node.level:
                    pkg = base.rsplit(".", node.level - 1)[0] if node.level > 1 else base
                    mod = f"{pkg}.{mod}" if mod else pkg
                targets = [f"{mod}.{a.name}" for a in node.names]  # a name or a submodule
            else:
                continue
            for t in targets:
                target = known(t) if t.split(".")[0] == "hopper_sim" else ""
                if target and target != name:
                    edges.setdefault(target, []).append(node.lineno)
    return graph


def cycles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _describe(graph, comp):
    return "; ".join(f"{a} -> {b} (line {', '.join(map(str, graph[a][b]))})"
                     for a in comp for b in sorted(graph[a]) if b in comp)


def test_the_graph_sees_module_level_and_function_local_imports():
    graph = import_graph()
    assert "hopper_sim.engine.simulation" in graph["hopper_sim.scene.build"]  # module level
    assert "hopper_sim.scene.build" in graph["hopper_sim.scene.config"]  # inside a function
    assert "hopper_sim.fingerprint" in graph["hopper_sim.compiled_cache"]  # from .x import y


def test_no_module_imports_one_that_imports_it():
    graph = import_graph()
    found = cycles(graph)
    assert not found, "import circles: " + " | ".join(_describe(graph, c) for c in found)

