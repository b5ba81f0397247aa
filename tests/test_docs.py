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
    paths = set(re.findall(r"`([\w/]+\.py)`", text))
    assert paths
    package = {p.name for p in (root / "sb3_adelta").rglob("*.py")} | {p.name for p in (root / "envs").glob("*.py")}
    for path in paths:  # a path from the repo root or from the package, or a module's file name
        if "/" in path:
            assert (root / path).is_file() or (root / "sb3_adelta" / path).is_file(), path
        else:
            assert path in package, path
    # dotted names such as `store.Unit` or `sweep.run_sweep` must resolve in the package (file names such as
    # `sweep.json` are not attributes)
    for module, name in set(re.findall(r"`(\w+)\.(\w+)`", text)):
        found = sorted((root / "sb3_adelta").rglob(f"{module}.py")) + sorted((root / "envs").glob(f"{module}.py"))
        if name not in ("py", "json", "yml", "md") and found:
            parts = found[0].relative_to(root).with_suffix("").parts
            dotted = ".".join(("sb3_adelta",) + parts if parts[0] == "envs" else parts)
            assert hasattr(importlib.import_module(dotted), name), f"{module}.{name}"
    assert "docs/architecture.md" in (root / "README.md").read_text()


def test_the_docs_link_only_to_files_and_sections_that_exist():
    root = Path(__file__).resolve().parents[1]
    docs = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    anchors = {}
    for doc in docs:
        prose = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)  # a code block's comments are no headings
        heads = re.findall(r"^#+ (.+)$", prose, flags=re.M)
        anchors[doc.resolve()] = {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}
    for doc in docs:
        for target in re.findall(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)", doc.read_text()):
            link, anchor = target
            if link.startswith("http"):
                continue
            path = (doc.parent / link).resolve() if link else doc.resolve()
            assert path.exists(), f"{doc.name}: {link}"
            if anchor and path.suffix == ".md":
                assert anchor in anchors[path], f"{doc.name}: {link}#{anchor}"


def test_every_dotted_path_in_the_docs_resolves():
    import importlib

    root = Path(__file__).resolve().parents[1]
    text = "\n".join(p.read_text() for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))])
    paths = set(re.findall(r"\bsb3_adelta(?:\.\w+)+", text))
    assert len(paths) > 10
    for path in paths:
        parts = path.split(".")
        for i in range(len(parts), 0, -1):  # the longest importable prefix, then attributes
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            for name in parts[i:]:
                assert hasattr(obj, name), path
                obj = getattr(obj, name)
            break
