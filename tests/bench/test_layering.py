"""The package's architecture, checked from its source: layers, cycles, function length,
and no task or method name compared as a string outside its registry."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("p2p_data", "p2p_models", "p2p_bench")
LAYER = {"p2p_data": 0, "p2p_models": 1, "p2p_bench": 2}
MAX_FUNCTION_LINES = 60


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Project modules ``name`` imports (at any depth), by their module names."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = name.split(".")[: -node.level + (path.name == "__init__.py") or None]
                base = ".".join([*here, base] if base else here)
            found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                      for a in node.names}
    return {m for m in found if m.split(".")[0] in PACKAGES and m != name}


def _with_packages(name: str, targets: set[str]) -> set[str]:
    """Importing ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` first: those packages
    are imported too (except ``name``'s own, which are already running)."""
    own = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
    out = set()
    for t in targets:
        parts = t.split(".")
        out |= {".".join(parts[:k]) for k in range(1, len(parts) + 1)}
    return {m for m in out - own - {name} if m in MODULES}


GRAPH = {n: _with_packages(n, _imports(n, p)) for n, p in MODULES.items()}


def test_the_graph_sees_the_imports_it_should():
    # known edges, so an empty graph cannot pass the tests below
    assert "p2p_data.store.schema" in GRAPH["p2p_data.store.episodes"]
    assert "p2p_data.tasks" in GRAPH["p2p_data.generation.config"]
    assert len(GRAPH) > 80


def test_layers_import_downwards_only():
    up = [(a, b) for a, deps in GRAPH.items() for b in deps
          if LAYER[b.split(".")[0]] > LAYER[a.split(".")[0]]]
    assert up == []


def test_no_import_cycle():
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(n: str, stack: list[str]) -> bool:
        state[n] = 1
        for m in sorted(GRAPH[n]):
            if state.get(m) == 1:
                cycle.extend([*stack[stack.index(m):], m] if m in stack else [n, m])
                return True
            if m not in state and visit(m, [*stack, m]):
                return True
        state[n] = 2
        return False

    assert not any(visit(n, [n]) for n in sorted(GRAPH) if n not in state), cycle


def test_the_store_imports_nothing_above_it():
    store = [n for n in GRAPH if n.startswith("p2p_data.store")]
    allowed = ("p2p_data.store", "p2p_data.errors", "p2p_data.config")
    outside = {(n, m) for n in store for m in GRAPH[n] if not m.startswith(allowed)}
    assert outside == set()


def test_reading_a_store_loads_no_simulator(block_store):
    code = ("import sys; from p2p_data import EpisodeDataset; import p2p_data.store; "
            f"item = EpisodeDataset({str(block_store)!r})[0]; "
            "print(sorted(m for m in sys.modules if m in ('pybullet', 'open3d', 'trimesh') "
            "or m.startswith(('p2p_data.tasks', 'p2p_data.sim', 'p2p_models', 'p2p_bench'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_no_function_is_longer_than_60_lines():
    long = [f"{p.relative_to(ROOT)}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1})"
            for p in MODULES.values() for n in ast.walk(ast.parse(p.read_text()))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
            and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []


def _name_comparisons(names: set[str], allowed: set[str]) -> list[str]:
    hits = []
    for mod, p in MODULES.items():
        if mod in allowed:
            continue
        for n in ast.walk(ast.parse(p.read_text())):
            if not isinstance(n, ast.Compare):
                continue
            consts = [c for c in [n.left, *n.comparators] if isinstance(c, ast.Constant)]
            consts += [e for c in n.comparators if isinstance(c, ast.Tuple | ast.Set | ast.List)
                       for e in c.elts if isinstance(e, ast.Constant)]
            if any(c.value in names for c in consts):
                hits.append(f"{p.relative_to(ROOT)}:{n.lineno}")
    return hits


def test_no_task_or_method_name_is_compared_as_a_string():
    from p2p_bench.methods import METHODS
    from p2p_data.tasks import TASKS

    registries = {"p2p_data.tasks", "p2p_bench.methods"}
    assert _name_comparisons(set(TASKS) | set(METHODS), registries) == []


def test_the_comparison_check_finds_one(tmp_path, monkeypatch):
    bad = tmp_path / "bad.py"
    bad.write_text('def f(task):\n    return task == "shelf"\n')
    monkeypatch.setitem(MODULES, "p2p_bench.bad", bad)
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert _name_comparisons({"shelf"}, set()) == ["bad.py:2"]


@pytest.mark.parametrize("pkg", [m for m in MODULES if MODULES[m].name == "__init__.py"])
def test_every_subpackage_says_what_lives_there(pkg):
    doc = ast.get_docstring(ast.parse(MODULES[pkg].read_text()))
    assert doc and len(doc) > 40, pkg
