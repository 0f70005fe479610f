"""The documentation site: `mkdocs build --strict` passes, and the pages say what the code does."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _missing_site_tools() -> str | None:
    for module, pip in (
        ("mkdocs", "mkdocs"),
        ("material", "mkdocs-material"),
        ("mkdocstrings", "mkdocstrings"),
        ("mkdocstrings_handlers.python", "mkdocstrings-python"),
    ):
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # a parent package is missing
            found = False
        if not found:
            return f"{pip} is not installed (the docs tools are not part of the test extras)"
    return None


def test_site_builds_strict_with_the_api_reference(tmp_path):
    reason = _missing_site_tools()
    if reason:
        pytest.skip(reason)
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # mkdocs-material's banner, not a warning
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stdout}\n{done.stderr}"
    page = (site / "api" / "stc.hierarchy" / "index.html").read_text(encoding="utf-8")
    for name in ("Hierarchy", "Task"):
        assert f'id="stc.hierarchy.{name}"' in page, f"stc.hierarchy page does not document {name}"
    assert (site / "index.html").is_file() and (site / "backends" / "index.html").is_file()


def test_backends_page_names_every_backend():
    from solvers.qp import BACKENDS
    from solvers.registry import COMPILED_CASCADES

    text = (DOCS / "backends.md").read_text(encoding="utf-8")
    absent = [name for name in [*BACKENDS, *COMPILED_CASCADES] if f"`{name}`" not in text]
    assert not absent, f"docs/backends.md does not list {absent} (tolerances table)"


def test_robot_page_stack_snippet_runs():
    text = (DOCS / "robot-and-stack.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    stack = [b for b in blocks if "Hierarchy(" in b]
    assert len(stack) == 1, "expected one runnable stack snippet on the robot page"
    scope: dict = {}
    exec(compile(stack[0], "docs/robot-and-stack.md", "exec"), scope)
    assert str(scope["sol"].status) == "solved"
    assert scope["qdot"].shape == (7,)
