"""ezc3d is in the ``test`` extra: CI (``CI`` set) fails without it; a local run skips, saying why."""

import importlib.util
import os

import pytest


@pytest.fixture
def ezc3d():
    if importlib.util.find_spec("ezc3d") is None:
        msg = "ezc3d (the mocap extra, also in the test extra) is not installed: C3D not checked"
        if os.environ.get("CI"):
            pytest.fail(msg + "; CI installs the test extra")
        pytest.skip(msg + "; set CI=1 to make this a failure")
