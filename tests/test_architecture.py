"""The package layers: every import under src/lgcf (module level and inside functions) goes down the declared
order or stays inside its own package, and no two packages import each other, directly or round a loop."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "lgcf"

# Lowest first. A package may import its own modules and packages of lower layers, nothing else.
# "lgcf" is the root __init__ (the version); "lgcf.__main__" is the entry point.
LAYERS = (
    ("lgcf", "errors"),
    ("choices", "limits", "numerics", "sampling"),
    ("fileio", "jit", "fields", "events"),
    ("params",),
    ("frames", "layout"),
    ("paths", "sensors", "plant"),
    ("drive", "estimation", "mpqp"),
    ("position",),
    ("safety",),
    ("controller",),
    ("analysis",),
    ("sim",),
    ("studies",),
    ("cli",),
    ("__main__",),
)


def package_of(module: str) -> str:
    """The layer unit of a dotted module name: lgcf.sim.api -> sim, lgcf.frames -> frames, lgcf -> lgcf."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "lgcf"


def module_name(file: Path) -> str:
    rel = file.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(module: str, source: str, is_package: bool) -> set[str]:
    """Every lgcf module ``module`` imports, at module level or inside functions and classes."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "lgcf")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "lgcf":
                out.add(target)
    return out


def package_graph(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """{package: packages it imports} from {module: modules it imports} (imports inside a package dropped)."""
    graph: dict[str, set[str]] = {}
    for module, targets in edges.items():
        src = package_of(module)
        graph.setdefault(src, set()).update(t for t in map(package_of, targets) if t != src)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one package (Tarjan), each sorted."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def upward_imports(edges: dict[str, set[str]], layers) -> list[str]:
    """Imports of a package from its own layer or a higher one, or of a package not in ``layers``."""
    level = {p: i for i, layer in enumerate(layers) for p in layer}
    bad = []
    for module, targets in sorted(edges.items()):
        src = package_of(module)
        for target in sorted(targets):
            dst = package_of(target)
            if src == dst:
                continue
            if src not in level or dst not in level:
                bad.append(f"{module} -> {target}: {src if src not in level else dst} is in no layer")
            elif level[dst] >= level[src]:
                bad.append(f"{module} -> {target}: {src} (layer {level[src]}) may not import {dst} "
                           f"(layer {level[dst]})")
    return bad


def lgcf_imports() -> dict[str, set[str]]:
    edges = {}
    for file in sorted(SRC.rglob("*.py")):
        name = module_name(file)
        edges[name] = imported_modules(name, file.read_text(encoding="utf-8"), file.name == "__init__.py")
    return edges


def test_no_import_cycle_between_packages():
    assert cycles(package_graph(lgcf_imports())) == []


def test_every_import_goes_down_the_layers():
    assert upward_imports(lgcf_imports(), LAYERS) == []


def test_every_package_has_a_layer_and_the_scan_sees_function_level_imports():
    edges = lgcf_imports()
    assert {package_of(m) for m in edges} == {p for layer in LAYERS for p in layer}
    assert "lgcf.mpqp.problem" in edges["lgcf.position.empc"]  # imported inside verify_law
    assert "lgcf" in edges["lgcf.cli"]  # ``from .. import __version__`` inside build_parser


def test_relative_imports_resolve():
    assert imported_modules("lgcf.sim.api", "from ..paths import load_path\nfrom .results import R\n",
                            False) == {"lgcf.paths", "lgcf.sim.results"}
    assert imported_modules("lgcf.cli", "from . import drive\nfrom .. import __version__\n", True) == {
        "lgcf.cli", "lgcf"}
    assert imported_modules("lgcf.studies.sweep.scenario", "def f():\n    from ...sim.api import simulate\n",
                            False) == {"lgcf.sim.api"}


# The checker on a synthetic graph: it must see a cycle hidden in a function and an upward import.
SYNTHETIC = {
    "lgcf.low.a": "def f():\n    from ..high.b import g\n",
    "lgcf.high.b": "from ..low.a import f\n",
    "lgcf.high": "from . import b\n",
}


@pytest.mark.parametrize("layers, expected_bad", [
    ((("low",), ("high",)), ["lgcf.low.a -> lgcf.high.b: low (layer 0) may not import high (layer 1)"]),
    ((("high",), ("low",)), ["lgcf.high.b -> lgcf.low.a: high (layer 0) may not import low (layer 1)"]),
    ((("low", "high"),), ["lgcf.high.b -> lgcf.low.a: high (layer 0) may not import low (layer 0)",
                          "lgcf.low.a -> lgcf.high.b: low (layer 0) may not import high (layer 0)"]),
    ((("low",),), ["lgcf.high.b -> lgcf.low.a: high is in no layer", "lgcf.low.a -> lgcf.high.b: high is in no layer"]),
])
def test_the_checker_finds_a_cycle_and_upward_imports(layers, expected_bad):
    edges = {m: imported_modules(m, text, m == "lgcf.high") for m, text in SYNTHETIC.items()}
    assert cycles(package_graph(edges)) == [["high", "low"]]
    assert upward_imports(edges, layers) == expected_bad
    edges["lgcf.low.a"] = set()
    assert cycles(package_graph(edges)) == []


# What the engines may know of the position controllers: the interface, the safe law's events, the command
# limiter and the registry; never a concrete controller, never its type.
CONTROLLER_INTERFACE = {"lgcf.position.base", "lgcf.position.feasibility", "lgcf.position.model",
                        "lgcf.position.registry"}


def controller_leaks(module: str, source: str) -> list[str]:
    """Imports of a concrete controller module and ``isinstance`` tests in the source of an engine module."""
    bad = [f"{module} imports {m}" for m in sorted(imported_modules(module, source, False))
           if m.startswith("lgcf.position") and m not in CONTROLLER_INTERFACE]
    bad += [f"{module}:{node.lineno} dispatches on a type" for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "isinstance"
            and any(name in ast.unparse(node.args[1]) for name in ("Controller", "MPC", "PI", "LQI"))]
    return bad


def test_the_engines_know_controllers_only_by_their_interface():
    """Adding a controller touches its own module and the registry: nothing in sim/ names one."""
    leaks = []
    for file in sorted((SRC / "sim").glob("*.py")):
        leaks += controller_leaks(module_name(file), file.read_text(encoding="utf-8"))
    assert leaks == []


def test_the_controller_check_can_fail():
    source = ("from ..position.empc import ExplicitMPC\nfrom ..position.base import STEP_SIGNATURE\n"
              "def f(c):\n    return isinstance(c, ExplicitMPC)\n")
    assert controller_leaks("lgcf.sim.x", source) == ["lgcf.sim.x imports lgcf.position.empc",
                                                      "lgcf.sim.x:4 dispatches on a type"]
