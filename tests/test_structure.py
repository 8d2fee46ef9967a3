"""The package's structure, read statically from its sources (nothing imported): no import
cycle (imports at any depth, also ``importlib.import_module("...")`` with a literal name),
the layers of CONTRIBUTING.md, and no test module importing another."""

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: The layers of CONTRIBUTING.md, lowest first: a module may import from its own layer
#: and the ones before it, never from a later one.
LAYERS = [
    ("the controller's math", ["hid_drake", "hid_drake.resources", "hid_drake.drake_log", "hid_drake.yaml_config",
                               "hid_drake.checks", "hid_drake.hqp", "hid_drake.formulation",
                               "hid_drake.tasks", "hid_drake.model", "hid_drake.hierarchy",
                               "hid_drake.inverse_dynamics", "hid_drake._core"]),
    ("systems and robots", ["hid_drake.systems", "hid_drake.robots", "hid_drake.robot_schema",
                            "hid_drake.robot_urdf", "hid_drake.robot_soles",
                            "hid_drake.robot_standing", "hid_drake.model_error",
                            "hid_drake.lcm", "hid_drake.models"]),
    ("diagrams", ["hid_drake.diagrams"]),
    ("experiments", ["hid_drake.experiments"]),
    ("command line", ["hid_drake.cli"]),
]


def _module_files() -> dict:
    """module name -> source file, for hid_drake/ and diagrams/ (hid_drake.diagrams)."""
    modules = {}
    for folder, package in ((ROOT / "hid_drake", "hid_drake"), (ROOT / "diagrams", "hid_drake.diagrams")):
        for path in folder.rglob("*.py"):
            if "hid_drake_lcmt" in path.parts:   # generated LCM message code
                continue
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join([package, *parts])] = path
    return modules


def _imports(name: str, path: Path, known: set) -> set:
    """The package modules that module ``name`` imports anywhere in its source (also
    in functions, and ``importlib.import_module`` of a literal)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()

    def add(target: str):
        while target and target not in known:   # a name inside a module: the module
            target = target.rpartition(".")[0]
        if target and target != name:
            found.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                add(f"{base}.{alias.name}")
        elif (isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name))
              and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant)):
            add(str(node.args[0].value))
    return {m for m in found if m.startswith("hid_drake")}


@functools.lru_cache(maxsize=1)
def _graph() -> dict:
    files = _module_files()
    known = set(files)
    return {name: _imports(name, path, known) for name, path in files.items()}


def _cycle(graph: dict):
    """One import cycle as a list of modules, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_module_graph_is_read():
    """The reader sees the imports it must (guards the tests below against an empty graph)."""
    graph = _graph()
    assert "hid_drake.diagrams.station" in graph["hid_drake.diagrams.simulation"]
    assert "hid_drake.hierarchy" in graph["hid_drake.diagrams.controller"]
    assert "hid_drake.diagrams.overrides" in graph["hid_drake.experiments.sweep"]   # in a function
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle():
    cycle = _cycle(_graph())
    assert cycle is None, " -> ".join(cycle)


def _layer(module: str) -> int:
    best, level = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), i
    assert level is not None, f"{module} is in no layer of CONTRIBUTING.md"
    return level


def test_every_import_respects_the_layers():
    wrong = []
    for module, imported in _graph().items():
        if module == "hid_drake":   # the package's __init__ only sets up its path
            continue
        for target in imported:
            if _layer(target) > _layer(module):
                wrong.append(f"{module} ({LAYERS[_layer(module)][0]}) imports {target} "
                             f"({LAYERS[_layer(target)][0]})")
    assert not wrong, "\n".join(sorted(wrong))


@pytest.mark.parametrize("path", sorted((ROOT / "tests").rglob("*.py")), ids=lambda p: p.name)
def test_no_test_module_imports_another(path):
    tests = {p.stem for p in (ROOT / "tests").rglob("test_*.py")} | {"conftest"}
    tree = ast.parse(path.read_text())
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {(node.module or "").split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and not node.level}
    assert not (imported & tests), f"{path.name} imports {sorted(imported & tests)}"


def test_the_command_modules_are_found_and_nothing_imports_the_cli_package():
    """hid_drake.cli finds its command modules (importlib, by name): none of the package's
    modules imports hid_drake.cli itself (but __main__), so that cannot close a cycle;
    every module of hid_drake/cli/ with a register() is a command."""
    from hid_drake import cli
    graph = _graph()
    importers = sorted(m for m, imported in graph.items() if "hid_drake.cli" in imported)
    assert importers == ["hid_drake.cli.__main__"]
    with_register = sorted(
        f"hid_drake.cli.{p.stem}" for p in (ROOT / "hid_drake" / "cli").glob("*.py")
        if any(isinstance(n, ast.FunctionDef) and n.name == "register"
               for n in ast.parse(p.read_text()).body))
    assert sorted(m.__name__ for m in cli.command_modules()) == with_register
    assert len(with_register) == len(cli.HELP_ORDER)
