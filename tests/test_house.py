"""The house rules a reader can hold in mind: modules of one job, functions of one screen.

No module of the three packages is over :data:`MODULE_LINES` lines unless its docstring says
why (a sentence containing "longer than 600 lines because"), and no function's code (its
docstring not counted) is over :data:`FUNCTION_LINES` lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("social_affect", "envs", "experiments")
MODULE_LINES = 600
FUNCTION_LINES = 80
REASON = "longer than 600 lines because"

MODULES = sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def _code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from ``def`` to the function's end, its docstring left out."""
    length = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        length -= first.end_lineno - first.lineno + 1
    return length


def long_functions(source: str) -> list[tuple[str, int]]:
    """Every function over :data:`FUNCTION_LINES` code lines, with its length."""
    return [
        (node.name, _code_lines(node))
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and _code_lines(node) > FUNCTION_LINES
    ]


def test_the_packages_have_modules():
    assert len(MODULES) > 20


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_module_is_short_or_says_why(path):
    source = path.read_text()
    lines = len(source.splitlines())
    if lines > MODULE_LINES:
        docstring = ast.get_docstring(ast.parse(source)) or ""
        assert REASON in docstring.lower(), (
            f"{path.relative_to(ROOT)} has {lines} lines; split it along its seams, or say in "
            f"its docstring why it is {REASON} ..."
        )


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_functions_fit_on_a_screen(path):
    assert long_functions(path.read_text()) == []


def test_a_long_function_is_caught():
    body = "\n".join(f"    x{i} = {i}" for i in range(FUNCTION_LINES))
    source = f'def f():\n    """Docs\n\n    more docs\n    """\n{body}\n'
    assert long_functions(source) == [("f", FUNCTION_LINES + 1)]
    shorter = 'def f():\n    """Docs."""\n' + "\n".join(body.splitlines()[1:]) + "\n"
    assert long_functions(shorter) == []
