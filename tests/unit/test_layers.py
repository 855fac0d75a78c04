"""The package's import layers (README, "Architecture"): a module imports only from lower layers, or from its
own package, and no module imports another module's private names."""
import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "dtfehydro"

#: Top-level modules and packages of dtfehydro by layer, lowest first.
LAYERS = [
    {"units", "morton", "periodic", "threads", "timing", "version"},
    {"validation"},
    {"parameters"},
    {"mesh", "io"},
    {"estimators"},
    {"parallel"},
    {"schemes", "cooling", "integrator"},
    {"ics", "distributed"},
    {"config"},
    {"simulation", "analysis"},
    {"bench"},
    {"precompile"},
    {"cli", "__init__"},
    {"__main__"},
]
LAYER = {name: k for k, names in enumerate(LAYERS) for name in names}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path


def _imports(module, path):
    """(imported dtfehydro module, names) of every import in a module, relative imports resolved."""
    parts = module.split(".") if module else []
    package = parts if path.name == "__init__.py" else parts[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif (node.module or "").startswith("dtfehydro"):
                target = node.module.removeprefix("dtfehydro").lstrip(".")
            else:
                continue
            yield target, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("dtfehydro."):
                    yield a.name.removeprefix("dtfehydro."), []


def _top(name):
    return name.split(".")[0] if name else "__init__"


def test_imports_go_down_the_layers():
    problems = []
    for module, path in _modules():
        own = _top(module)
        for target, names in _imports(module, path):
            top = _top(target)
            if top == own:
                continue
            if LAYER[top] >= LAYER[own]:
                problems.append(f"{module} (layer {LAYER[own]}) imports {target} (layer {LAYER[top]})")
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private:
                problems.append(f"{module} imports private names {private} from {target}")
    assert not problems, problems


def test_every_module_has_a_layer():
    assert {_top(m) for m, _ in _modules()} <= set(LAYER)
