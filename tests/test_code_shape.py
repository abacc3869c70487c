"""The package's functions stay small: none longer than 60 lines or taking more than 12
parameters, in mpsph/, decomposition/ and io/ (a long function is one doing several jobs; a long
parameter list, a bundle that wants a name)."""
import ast

from conftest import ROOT

MAX_LINES, MAX_PARAMS = 60, 12


def functions():
    """(where, lines, parameters) of every function and method of the package's source."""
    for folder in ("mpsph", "decomposition", "io"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    a = node.args
                    params = len(a.posonlyargs + a.args + a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
                    lines = node.end_lineno - node.lineno + 1
                    yield f"{path.relative_to(ROOT)}:{node.lineno} {node.name}", lines, params


def test_no_function_is_too_long_or_takes_too_many_parameters():
    found = list(functions())
    assert len(found) > 300, "the scan found the package's functions"
    wrong = [f"{where}: {lines} lines, {params} parameters" for where, lines, params in found
             if lines > MAX_LINES or params > MAX_PARAMS]
    assert not wrong, "\n".join(wrong)
