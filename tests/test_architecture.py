"""The import graph, computed from the source: no cycle anywhere, and data flowing one way through the layers.

The layers are docs/architecture.md's; a module may import its own package and the layers below it.
Every import counts, including those inside functions: a lazy import that reaches up is still a back-edge.
"""

import ast
from collections import defaultdict
from pathlib import Path

import equipoise

SRC = Path(equipoise.__file__).resolve().parent

# bottom -> top; packages on one line share a layer and may not import each other
LAYERS = [
    ["errors"],
    ["results"],
    ["model"],
    ["dynamics"],
    ["equipment"],
    ["system"],
    ["integrate"],
    ["codegen"],
    ["simulation"],
    ["export"],
    ["fmi"],
    ["cases"],
    ["scenario"],
    ["driven", "coupling"],
    ["prediction"],
    ["design"],
    ["report"],
    ["studies"],
    ["sweeps"],
    ["bench"],
    ["cli"],
]
ROOT_MODULES = {"__init__", "__main__"}  # the package root re-exports; __main__ runs the CLI


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        out = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            out |= {t for t in targets if t in modules and t != name}
        graph[name] = out
    return graph


def _cycles(graph) -> list[list[str]]:
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_no_import_cycle():
    assert _cycles(_import_graph()) == []


def test_every_package_has_a_layer():
    layered = {p for layer in LAYERS for p in layer}
    present = {_top(m) for m in _import_graph()} - ROOT_MODULES
    assert present <= layered, f"packages without a layer (add them to LAYERS and docs/architecture.md): " \
                               f"{sorted(present - layered)}"


def test_imports_go_down_the_layers():
    level = {p: i for i, layer in enumerate(LAYERS) for p in layer}
    back = defaultdict(list)
    for mod, targets in _import_graph().items():
        src = _top(mod)
        if src in ROOT_MODULES:
            continue
        for t in targets:
            dst = _top(t)
            if dst == src:
                continue
            if dst in ROOT_MODULES or level[dst] >= level[src]:
                back[mod].append(t)
    assert not back, "imports that reach up or sideways: " + "; ".join(
        f"{m} -> {', '.join(sorted(ts))}" for m, ts in sorted(back.items()))


def test_no_loose_modules_beside_the_packages():
    loose = sorted(p.stem for p in SRC.glob("*.py"))
    assert loose == ["__init__", "__main__", "errors"], loose


def test_the_architecture_doc_names_every_layer():
    doc = (SRC.parents[1] / "docs" / "architecture.md").read_text()
    shown = {p: f"`{p}.py`" if (SRC / f"{p}.py").exists() else f"`{p}/`" for layer in LAYERS for p in layer}
    missing = [p for p, name in shown.items() if name not in doc]
    assert not missing, f"docs/architecture.md does not show {missing}"
