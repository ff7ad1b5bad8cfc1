"""Root conftest: headless plotting, and the browser suite only on request."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption("--browser", action="store_true", default=False,
                     help="also run tests/browser (JupyterLab in headless Chromium)")


def pytest_ignore_collect(collection_path, config):
    if "browser" in collection_path.parts and not config.getoption("--browser"):
        return True
    return None
