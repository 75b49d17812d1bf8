"""The shape of the code (docs/design.md §1): the subpackages are floors of the paper's schematic and a
module imports only from its own floor or the floors above it, with no circle of imports; no function
over 80 lines, no module over 400; no module named like a standard-library one; a test file for every
module at the mirrored path; and the repository cites nothing outside itself."""

import ast
import re
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mjcplan"
ROOT = PACKAGE.parent
TESTS = ROOT / "tests"
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 400
# Top to bottom, the order data flows in; the top-level modules (scene, poses, errors, ...) are floor 0
# and the package's own __init__ (the public face) is below everything.
FLOORS = {"contact": 1, "robot": 1, "grasping": 2, "planning": 3, "files": 4, "envs": 5, "cli": 6}
PUBLIC_FACE = 7
NO_TESTS = {"__init__", "__main__"}  # boilerplate (test_packaging runs python -m mjcplan)


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted name -> file, for every module of the package (subpackages included)."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def floor(name: str) -> int:
    parts = name.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return PUBLIC_FACE
    return FLOORS.get(parts[1], 0)


def imports(path: Path, known: dict) -> set[str]:
    """The package's modules ``path`` imports, at module level or inside functions (``__version__`` from the
    package itself excepted: it is a constant, not the public face)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == PACKAGE.name:
            if node.module == PACKAGE.name:
                found |= {f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                          for a in node.names if a.name != "__version__"}
            else:
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == PACKAGE.name}
    return found


def upward_imports(known: dict) -> list[str]:
    return [f"{name} (floor {floor(name)}) imports {target} (floor {floor(target)})"
            for name, path in known.items() for target in sorted(imports(path, known)) if floor(target) > floor(name)]


def import_circles(known: dict) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph = {name: [t for t in imports(path, known) if t in known] for name, path in known.items()}
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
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
                circles.append(sorted(component))

    for name in graph:
        if name not in index:
            visit(name)
    return circles


def functions(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            start = min([node.lineno] + [d.lineno for d in node.decorator_list])
            yield node.name, node.lineno, node.end_lineno - start + 1


def test_no_import_goes_up_a_floor_and_none_goes_round_in_a_circle():
    known = modules()
    assert not upward_imports(known), "imports from a lower floor: " + "; ".join(upward_imports(known))
    assert not import_circles(known), f"circles of imports: {import_circles(known)}"


def test_the_floor_checks_see_an_upward_import_and_a_circle(tmp_path):
    package = tmp_path / PACKAGE.name
    for folder in ("contact", "planning"):
        (package / folder).mkdir(parents=True)
        (package / folder / "__init__.py").write_text("")
    (package / "__init__.py").write_text("")
    (package / "scene.py").write_text(f"from {PACKAGE.name}.poses import x\n")
    (package / "poses.py").write_text(f"def f():\n    from {PACKAGE.name}.scene import y\n")  # a circle, inside a function
    (package / "contact" / "crust.py").write_text(f"from {PACKAGE.name}.planning.rrt import RRT\n")
    (package / "planning" / "rrt.py").write_text(f"from {PACKAGE.name}.contact.crust import classify\n")
    known = modules(package)
    assert upward_imports(known) == [f"{PACKAGE.name}.contact.crust (floor 1) imports {PACKAGE.name}.planning.rrt (floor 3)"]
    assert sorted(import_circles(known)) == [[f"{PACKAGE.name}.contact.crust", f"{PACKAGE.name}.planning.rrt"],
                                             [f"{PACKAGE.name}.poses", f"{PACKAGE.name}.scene"]]


def test_no_function_is_over_80_lines_and_no_module_over_400():
    long = [f"{path.relative_to(ROOT)}:{line} {name} ({length} lines)" for path in modules().values()
            for name, line, length in functions(path) if length > MAX_FUNCTION_LINES]
    assert not long, f"split these into functions of at most {MAX_FUNCTION_LINES} lines: " + "; ".join(long)
    big = [f"{path.relative_to(ROOT)} ({n} lines)" for path in modules().values()
           if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES]
    assert not big, f"split these modules (at most {MAX_MODULE_LINES} lines): " + "; ".join(big)


def test_the_line_count_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    source = tmp_path / "long.py"
    source.write_text(f"@staticmethod\ndef long():\n{body}\n\ndef short():\n    return 1\n")
    assert {name: length for name, _, length in functions(source)} == {"long": MAX_FUNCTION_LINES + 2, "short": 2}


def test_no_module_or_subpackage_shadows_the_standard_library():
    shadowing = sorted({part for name in modules() for part in name.split(".")[1:]} & set(sys.stdlib_module_names))
    assert not shadowing, f"rename: {shadowing} (an 'import {shadowing[0]}' beside them is ambiguous)"
    assert "inspect" in sys.stdlib_module_names and "io" in sys.stdlib_module_names  # names the check must see


def test_no_public_name_is_also_a_submodule():
    """``mjcplan.replay`` is the function: no ``mjcplan/replay.py`` for ``import mjcplan.replay`` to find."""
    import mjcplan
    from mjcplan import replay

    assert callable(mjcplan.replay) and replay is mjcplan.replay
    top = {name.split(".")[1] for name in modules() if name.count(".") >= 1}
    assert not (set(mjcplan.__all__) - {"envs"}) & top  # envs is the dm_control subpackage, on purpose


def test_every_module_has_a_test_file_at_the_mirrored_path():
    missing = []
    for name, path in modules().items():
        if path.stem in NO_TESTS:
            continue
        folder = path.parent.relative_to(PACKAGE)
        test = TESTS / folder / f"test_{path.stem}.py"
        if not test.is_file():
            missing.append(f"{path.relative_to(ROOT)} -> {test.relative_to(ROOT)}")
    assert not missing, "modules without a test file: " + ", ".join(missing)


def test_the_repository_cites_nothing_outside_itself():
    """Code and docs cite the paper, docs/design.md or a source with its repository, never a team guide or
    an issue tracker that a reader of the repository cannot open."""
    tracked = subprocess.run(["git", "ls-files", "mjcplan", "mjcf", "benchmarks", "tests", "docs", "README.md"],
                             cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode != 0:  # not a git checkout (an unpacked sdist): read the folders as they are
        paths = [p for d in ("mjcplan", "mjcf", "benchmarks", "tests", "docs") for p in (ROOT / d).rglob("*") if p.is_file()]
    else:
        paths = [ROOT / line for line in tracked.stdout.splitlines()]
    guide = "GUI" + "DE"  # spelled in two so that this line is not a citation itself
    pattern = re.compile(rf"\b{guide}\b|(?i:\bissue #?\d+\b)")
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in paths if p.suffix in (".py", ".md", ".xml", ".txt")
            for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1) if pattern.search(line)]
    assert not hits, "cites a guide or an issue outside the repository: " + ", ".join(hits[:10])
