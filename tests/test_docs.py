"""The examples in the docstrings run and print what they say."""

import doctest
import re
from pathlib import Path

import pytest

import sb3_adelta.envs.bicycle
import sb3_adelta.envs.pendulum
import sb3_adelta.wrappers


@pytest.mark.parametrize("module", [sb3_adelta.envs.pendulum, sb3_adelta.envs.bicycle, sb3_adelta.wrappers])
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
