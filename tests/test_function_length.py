"""No function of the package is longer than about a screen, except compiled numerical kernels.

A numba kernel (the contact overlap, the integrator loops) keeps its loop in one function on
purpose: splitting it costs calls in the hot path or inlined copies of the same code. Every
other function over :data:`MAX_LINES` is a defect to split into named steps.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "kneesim"
#: Longest function, decorators and docstring included [lines] (docs/development.md).
MAX_LINES = 60


def _is_compiled(node: ast.FunctionDef) -> bool:
    """Decorated by ``numba.njit`` / ``numba.jit`` (with or without arguments)."""
    for decorator in node.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in ("njit", "jit"):
            return True
    return False


def _long_functions() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            length = node.end_lineno - first + 1
            if length > MAX_LINES and not _is_compiled(node):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} "
                             f"{node.name} ({length} lines)")  # fmt: skip
    return found


def test_no_long_function_outside_the_compiled_kernels():
    assert _long_functions() == []


def test_the_rule_sees_a_long_plain_function_and_spares_a_kernel():
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_LINES))
    plain = ast.parse(f"def f():\n{body}").body[0]
    kernel = ast.parse(f"@numba.njit(cache=True)\ndef g():\n{body}").body[0]
    assert plain.end_lineno - plain.lineno + 1 > MAX_LINES
    assert not _is_compiled(plain) and _is_compiled(kernel)
