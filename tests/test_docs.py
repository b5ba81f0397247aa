"""The examples in the docstrings run and print what they say."""

import doctest

import pytest

import sb3_adelta.envs.bicycle
import sb3_adelta.envs.pendulum
import sb3_adelta.wrappers


@pytest.mark.parametrize("module", [sb3_adelta.envs.pendulum, sb3_adelta.envs.bicycle, sb3_adelta.wrappers])
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
