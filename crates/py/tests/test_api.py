"""The public surface: docstrings on every function and method, stubs that match the module,
the README's Python example runs as written."""

import ast
import inspect
import io
import os
import contextlib
import re
from pathlib import Path

import hsv
from conftest import REPO

STUB = REPO / "crates" / "py" / "python" / "hsv" / "__init__.pyi"


def public_callables():
    yield "atmosphere", hsv.atmosphere
    for name in ("solve", "solve_problem", "read_mcap"):
        yield name, getattr(hsv, name)
    for cls in (hsv.Table, hsv.Vehicle, hsv.Result):
        yield cls.__name__, cls
        for name, obj in vars(cls).items():
            if not name.startswith("__") or name == "__call__":
                yield f"{cls.__name__}.{name}", obj


def test_every_function_and_method_has_a_docstring():
    missing = [n for n, obj in public_callables() if not (getattr(obj, "__doc__", None) or "").strip()]
    assert not missing, missing


def test_help_atmosphere_is_useful():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        help(hsv.atmosphere)
    text = buf.getvalue()
    assert "atmosphere(altitude, model='us76', units='si')" in text
    for word in ("GEOMETRIC altitude", "us76", "table1km", "smooth", "kg/m^3", "slug/ft^3", "drho_dh", "ValueError"):
        assert word in text, word


def test_help_solve_is_useful():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        help(hsv.solve)
    text = buf.getvalue()
    sig = str(inspect.signature(hsv.solve))
    assert sig.startswith("(config") and all(f"{a}:" in sig for a in ("leg", "progress", "output")), sig
    for word in ("hsv solve --leg N", "TOML text", "progress(iteration, cost, violation, optimality, wall_s)",
                 "0.2 s", "Ctrl-C", "interrupted", "InterruptedWarning", "ConfigError", "SolveError", "GIL"):
        assert word in text, word
    for fn in (hsv.solve_problem, hsv.read_mcap):
        assert "hsv solve" in fn.__doc__


def test_signatures_visible():
    assert str(inspect.signature(hsv.Table)) == (
        "(axes, values, scheme='draper', slopes='draper', extrapolate='clamp', names=None, name='table')"
    )
    assert "mask=False" in str(inspect.signature(hsv.Table.eval))
    assert "elevon=None" in str(inspect.signature(hsv.Vehicle.seven_state))


def test_stubs_match_the_module():
    tree = ast.parse(STUB.read_text())
    top = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    top |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    runtime = set(hsv.__all__) - {"__version__"}
    assert runtime <= top, runtime - top
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name in ("Table", "Vehicle", "Result"):
            cls = getattr(hsv, node.name)
            stubbed = {n.name for n in node.body if isinstance(n, ast.FunctionDef)
                       and (not n.name.startswith("__") or n.name == "__call__")}
            actual = {n for n in vars(cls) if not n.startswith("__") or n == "__call__"}
            assert stubbed == actual, (node.name, stubbed ^ actual)
    assert (STUB.parent / "py.typed").exists()


def test_readme_python_example_runs():
    text = (REPO / "README.md").read_text()
    section = text.split("## Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        ns = {}
        exec(compile(code, "README.md", "exec"), ns)
    finally:
        os.chdir(cwd)
    assert ns["f"].shape == (1, 7) and ns["f_x"].shape == (1, 7, 7) and ns["values"].shape == (2,)
