"""Shared fixtures.  Plotting is headless: MPLBACKEND=Agg before matplotlib loads."""
import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, os.path.dirname(__file__))      # test_load reuses test_guards' cases

import pytest  # noqa: E402

from nutrunner_helpers.loading.parameters import DATA_DIR, load_parameters  # noqa: E402


@pytest.fixture(scope="session")
def params():
    return load_parameters()


@pytest.fixture()
def data_copy(tmp_path) -> Path:
    """A writable copy of data/ that a test may break."""
    dst = tmp_path / "data"
    shutil.copytree(DATA_DIR, dst)
    return dst
