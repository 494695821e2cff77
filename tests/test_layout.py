"""The code's layout rules that a reader can check by machine: no function over 60 lines, the Warp kernel
bodies aside (a kernel is one GPU function and reads best whole; the factory around kernels counts without
them)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 60
SOURCES = ["calligraphy", "envs", "losses", "sweeps", "tests"]


def python_files():
    yield from sorted(ROOT.glob("*.py"))
    for top in SOURCES:
        yield from sorted((ROOT / top).rglob("*.py"))


def is_warp_kernel(node) -> bool:
    """@wp.kernel, @wp.func and their called forms (@wp.kernel(module="unique"))."""
    for d in node.decorator_list:
        name = ast.unparse(d.func if isinstance(d, ast.Call) else d)
        if name.split(".")[0] in ("wp", "warp") and name.split(".")[-1] in ("kernel", "func"):
            return True
    return False


def span(node) -> tuple[int, int]:
    """A definition's first line (its first decorator's) and last line."""
    return min([node.lineno, *(d.lineno for d in node.decorator_list)]), node.end_lineno


def length(node) -> int:
    """The function's lines, from its def to its last line, less those of the Warp kernels defined in it."""
    kernels = [
        span(n) for n in ast.walk(node) if n is not node and isinstance(n, ast.FunctionDef) and is_warp_kernel(n)
    ]
    outermost = [k for k in kernels if not any(o != k and o[0] <= k[0] <= o[1] for o in kernels)]
    return node.end_lineno - node.lineno + 1 - sum(last - first + 1 for first, last in outermost)


def long_functions(source: str, name: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source, name)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not is_warp_kernel(node):
            if (n := length(node)) > MAX_LINES:
                found.append(f"{name}:{node.lineno} {node.name}: {n} lines")
    return found


def test_no_function_is_over_60_lines_outside_the_warp_kernel_bodies():
    files = list(python_files())
    assert len(files) > 100  # the tree was found
    found = [f for p in files for f in long_functions(p.read_text(), str(p.relative_to(ROOT)))]
    assert not found, "functions over 60 lines (split them):\n" + "\n".join(found)


def test_the_line_count_sees_a_long_function_and_skips_only_kernel_bodies():
    def lines(n: int, indent: str = "    ") -> str:
        return "".join(f"{indent}x{i} = {i}\n" for i in range(n))

    kernel = "    @wp.kernel(module='unique')\n    def k():\n" + lines(MAX_LINES, "        ")
    assert long_functions(f"def f():\n{lines(MAX_LINES)}", "f.py") == [f"f.py:1 f: {MAX_LINES + 1} lines"]
    assert long_functions(f"def f():\n{lines(MAX_LINES - 1)}", "f.py") == []
    assert long_functions(f"@wp.kernel\ndef k():\n{lines(MAX_LINES)}", "k.py") == []  # a kernel, at any length
    assert long_functions(f"def factory():\n{kernel}    return k\n", "k.py") == []  # 64 lines, 62 of them a kernel
    found = long_functions(f"def factory():\n{kernel}{lines(MAX_LINES)}", "k.py")
    assert found == [f"k.py:1 factory: {MAX_LINES + 1} lines"]  # the factory's own lines still count
