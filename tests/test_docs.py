"""The examples in the docstrings run and print what they say."""

import doctest
import re
from pathlib import Path

import pytest

import sb3_adelta.envs.bicycle
import sb3_adelta.envs.pendulum
import sb3_adelta.frontends.wrappers


@pytest.mark.parametrize("module", [sb3_adelta.envs.pendulum, sb3_adelta.envs.bicycle, sb3_adelta.frontends.wrappers])
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_readme_images_exist_and_are_png():
    root = Path(__file__).resolve().parents[1]
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (root / "README.md").read_text())
    assert images, "the README shows at least one plot"
    for image in images:
        path = root / image
        assert path.is_file(), image
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", image


def test_architecture_names_only_files_and_functions_that_exist():
    import importlib

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "architecture.md").read_text()
    files = set(re.findall(r"`((?:envs|sb3_adelta)/[\w/]+\.py)`", text))
    modules = set(re.findall(r"`(\w+\.py)`", text))
    assert files and modules
    for f in files:
        assert (root / f).is_file(), f
    package = {p.name for p in (root / "sb3_adelta").rglob("*.py")} | {p.name for p in (root / "envs").glob("*.py")}
    for m in modules:
        assert m in package, m
    # dotted names such as `batch.lspi` or `sweep.run_sweep` must resolve in the package (file names such as
    # `sweep.json` are not attributes)
    for module, name in set(re.findall(r"`(\w+)\.(\w+)`", text)):
        found = sorted((root / "sb3_adelta").rglob(f"{module}.py"))
        if name not in ("py", "json") and found:
            dotted = ".".join(found[0].relative_to(root).with_suffix("").parts)
            assert hasattr(importlib.import_module(dotted), name), f"{module}.{name}"
    assert "docs/architecture.md" in (root / "README.md").read_text()
