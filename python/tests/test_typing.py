"""The typed face (`__init__.pyi`, `py.typed`) is installed and matches the module."""
import ast
import inspect
import pathlib

import postgrasp as pg

PKG = pathlib.Path(pg.__file__).parent


def _stub():
    return ast.parse((PKG / "__init__.pyi").read_text())


def _params(node):
    a = node.args
    return [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs if x.arg != "self"]


def test_the_stub_and_py_typed_are_installed():
    assert (PKG / "py.typed").is_file()
    assert (PKG / "__init__.pyi").is_file()


def test_every_stub_signature_is_the_module_s():
    checked = 0
    for node in _stub().body:
        if isinstance(node, ast.FunctionDef):
            real = inspect.signature(getattr(pg, node.name))
            assert _params(node) == list(real.parameters), node.name
            checked += 1
        elif isinstance(node, ast.ClassDef):
            cls = getattr(pg, node.name)
            for m in node.body:
                if isinstance(m, ast.FunctionDef):
                    real = inspect.signature(getattr(cls, m.name))
                    assert _params(m) == [p for p in real.parameters if p != "self"], f"{node.name}.{m.name}"
                    checked += 1
    assert checked >= 13
    # every public name of the module is in the stub
    stubbed = {n.name for n in _stub().body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    public = {n for n, v in vars(pg).items()
              if not n.startswith("_") and (inspect.isfunction(v) or inspect.isclass(v))
              and getattr(v, "__module__", "") == "postgrasp"}
    assert public <= stubbed, public - stubbed


def test_a_wrong_stub_is_caught():
    tree = ast.parse("def fk(urdf, base, q): ...")
    assert _params(tree.body[0]) != list(inspect.signature(pg.fk).parameters)
