"""The package's dependency direction (README, "The model, as code"), read from the source with `ast`.

Every `import` counts, at module level or inside a function, so a lazy import cannot hide a
circle or a layer violation.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "jaxvo"


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The jaxvo modules (and third-party top-level names) that `path` imports."""
    out = set()
    mod = _module(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return out


GRAPH = {_module(p): _imports(p) for p in ROOT.rglob("*.py")}
MODULES = set(GRAPH)


def _deps(mod: str) -> set[str]:
    """The jaxvo modules `mod` imports (an `import jaxvo.x.y` names jaxvo.x.y, not its parents)."""
    return {m for m in GRAPH[mod] if m in MODULES and m != mod and m != "jaxvo"}


def _under(mods, prefix):
    return sorted(m for m in mods if m == prefix or m.startswith(prefix + "."))


def test_no_import_circles():
    """A depth-first search over the module graph finds no cycle (packages' __init__ excluded:
    they re-export their own submodules)."""
    graph = {m: {d for d in _deps(m) if not d.startswith(m + ".")} for m in MODULES}
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                pytest.fail("import circle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"

    for m in sorted(MODULES):
        if m not in state:
            visit(m)


@pytest.mark.parametrize("layer, forbidden", [
    ("jaxvo.meta", ("jaxvo.data", "jaxvo.eval", "jaxvo.train", "jaxvo.run", "jaxvo.commands", "tqdm")),
    ("jaxvo.nets", ("jaxvo.data", "jaxvo.eval", "jaxvo.train", "jaxvo.run", "jaxvo.meta", "jaxvo.losses")),
    ("jaxvo.geometry", ("jaxvo.nets", "jaxvo.losses", "jaxvo.meta", "jaxvo.train", "jaxvo.run", "flax")),
    ("jaxvo.losses", ("jaxvo.nets", "jaxvo.meta", "jaxvo.train", "jaxvo.run", "jaxvo.data", "jaxvo.eval")),
    ("jaxvo.model_io", ("jaxvo.train", "jaxvo.run", "optax")),
    ("jaxvo.run.adapt", ("jaxvo.train",)),
    ("jaxvo.commands.adapt", ("jaxvo.train",)),
    ("jaxvo.eval", ("jaxvo.train", "jaxvo.run", "jaxvo.meta", "jaxvo.nets", "jax")),
    # The statistics algebra of section 4.3 is plain JAX; AlignedNorm is its one Flax layer.
    ("jaxvo.nets.statistics", ("flax", "jaxvo")),
])
def test_layer_imports(layer, forbidden):
    bad = [(m, d) for m in _under(MODULES, layer) for d in sorted(GRAPH[m])
           if any(d == f or d.startswith(f + ".") for f in forbidden)]
    assert not bad, f"{layer} must not import {forbidden}: " + ", ".join(f"{m} imports {d}" for m, d in bad)


def test_flax_only_in_model():
    users = sorted(m for m in MODULES if any(d == "flax" or d.startswith("flax.") for d in GRAPH[m]))
    assert all(m.startswith("jaxvo.nets") for m in users), users
