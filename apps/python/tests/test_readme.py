"""A newcomer's path: the README's Python snippets run as written, from another directory."""

import re
import subprocess
import sys

import pytest


def snippet(root, marker):
    text = (root / "README.md").read_text()
    m = re.search(rf"<!-- {marker} -->\n```(\w+)\n(.*?)```", text, re.S)
    assert m, f"README has no block after <!-- {marker} -->"
    return m.group(2)


def test_install_line_is_pip_install_of_the_package(root):
    lines = [l for l in snippet(root, "python-install").splitlines() if l.strip()]
    assert lines == ["pip install ./apps/python"]


@pytest.mark.parametrize("marker", ["python-quickstart", "python-plugin-example"])
def test_snippet_runs_from_another_directory(tmp_path, root, marker):
    code = snippet(root, marker)
    if marker == "python-quickstart":
        assert len([l for l in code.splitlines() if l.strip()]) <= 5
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip()


def test_stubs_cover_the_extension_module(root):
    import ast

    import synhand._synhand as ext

    tree = ast.parse((root / "apps/python/python/synhand/_synhand.pyi").read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    stubbed |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    public = {n for n in dir(ext) if not n.startswith("_")} | {"__version__"}
    assert public - stubbed - {"__version__"} == set()
    for cls in ("Pipeline", "Hand", "SynergyModel", "Monitor", "Sender", "Config"):
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
        names = {f.name for f in node.body if isinstance(f, ast.FunctionDef)}
        members = {m for m in dir(getattr(ext, cls)) if not m.startswith("_")}
        assert members - names == set(), cls


def test_command_line_script_and_help():
    import synhand

    r = subprocess.run([sys.executable, "-m", "synhand", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("synhand ")
    r = subprocess.run([sys.executable, "-m", "synhand", "no-such-command"], capture_output=True, text=True)
    assert r.returncode == 2 and "unrecognized subcommand" in r.stderr
    assert "one control step" in synhand.Pipeline.step.__doc__.lower()
