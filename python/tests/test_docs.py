"""The Python examples of the README, the gripper guide and the Python guide, run as
written from the repository root: each must run to its end, and the README's must find
a collision-free best grasp."""

import contextlib
import io
import os
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNNABLE = ["README.md", "docs/guide/grippers.md", "docs/guide/python.md"]


def blocks(doc):
    return re.findall(r"```python\n(.*?)```", (ROOT / doc).read_text(), re.S)


@pytest.mark.parametrize("doc", RUNNABLE)
def test_the_docs_python_examples_run(doc, monkeypatch):
    found = blocks(doc)
    assert found, f"{doc}: no python example"
    monkeypatch.chdir(ROOT)
    for i, code in enumerate(found):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"{doc}, python example {i + 1}", "exec"), {})
        if doc == "README.md":
            best, cost, free = out.getvalue().split()
            assert int(best) >= 0 and float(cost) > 0 and free == "True", out.getvalue()


def test_a_broken_example_is_caught(monkeypatch):
    # the same harness on an example naming a file that is not there
    monkeypatch.chdir(ROOT)
    code = blocks("docs/guide/grippers.md")[0].replace("assets/objects/can.obj", "assets/objects/mug.obj")
    with pytest.raises(Exception, match="mug.obj"):
        exec(compile(code, "broken example", "exec"), {})
