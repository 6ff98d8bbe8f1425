"""engine.memory: numpy's huge-page advice is declined by ``import engine`` (see the module's
docstring for why), and a user's NUMPY_MADVISE_HUGEPAGE is respected."""

import numpy as np
import pytest

import engine  # noqa: F401  (the import is what declines the advice)
from engine.memory import decline_numpy_huge_pages

switch = getattr(np._core.multiarray, "_set_madvise_hugepage", None)
pytestmark = pytest.mark.skipif(switch is None, reason="this numpy has no huge-page switch")


def test_import_engine_declined_the_advice():
    was_on = switch(False)  # returns the state before this call
    assert was_on is False


def test_the_users_environment_variable_is_respected():
    before = switch(True)
    try:
        assert decline_numpy_huge_pages({"NUMPY_MADVISE_HUGEPAGE": "1"}) is True
        assert switch(True) is True  # still on: not declined
        assert decline_numpy_huge_pages({}) is False
        assert switch(False) is False  # declined
    finally:
        switch(before)
