"""The shape of the code: no function in mjcplan/ over 80 lines, no module of mjcplan/
named like a standard-library module, and a test file for every module."""

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mjcplan"
TESTS = Path(__file__).resolve().parent
MAX_LINES = 80
NO_TESTS = {"__init__", "__main__"}  # boilerplate (test_packaging runs python -m mjcplan)


def functions(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            start = min([node.lineno] + [d.lineno for d in node.decorator_list])
            yield node.name, node.lineno, node.end_lineno - start + 1


def test_no_function_is_over_80_lines():
    long = [f"{path.name}:{line} {name} ({length} lines)" for path in sorted(PACKAGE.glob("*.py"))
            for name, line, length in functions(path) if length > MAX_LINES]
    assert not long, f"split these into functions of at most {MAX_LINES} lines: " + "; ".join(long)


def test_the_line_count_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    source = tmp_path / "long.py"
    source.write_text(f"@staticmethod\ndef long():\n{body}\n\ndef short():\n    return 1\n")
    assert {name: length for name, _, length in functions(source)} == {"long": MAX_LINES + 2, "short": 2}


def test_no_module_shadows_the_standard_library():
    shadowing = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem in sys.stdlib_module_names)
    assert not shadowing, f"rename: {shadowing} (an 'import {shadowing[0]}' beside them is ambiguous)"
    assert "inspect" in sys.stdlib_module_names  # the check itself sees the name mjcplan once had


def test_no_public_name_is_also_a_submodule():
    """``mjcplan.replay`` is the function: no ``mjcplan/replay.py`` for ``import mjcplan.replay`` to find."""
    import mjcplan
    from mjcplan import replay

    assert callable(mjcplan.replay) and replay is mjcplan.replay
    submodules = {p.stem for p in PACKAGE.glob("*.py")}
    assert not (set(mjcplan.__all__) - {"envs"}) & submodules  # envs is the dm_control submodule, on purpose


def test_every_module_has_a_test_file():
    missing = []
    for path in sorted(PACKAGE.glob("*.py")):
        if path.stem in NO_TESTS:
            continue
        test = f"test_{path.stem}"
        if not (TESTS / f"{test}.py").is_file():
            missing.append(f"{path.name} -> tests/{test}.py")
    assert not missing, "modules without a test file: " + ", ".join(missing)
