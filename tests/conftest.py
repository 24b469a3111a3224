"""pytest configuration: draw figures off-screen (the notebooks keep their inline backend); a test marked with
why it is slow (install, cluster, paper, subprocess, budget, browser; pyproject.toml) is marked slow too."""
import matplotlib
import pytest

matplotlib.use("Agg")

#: The markers that say why a test is slow; each implies ``slow``, which make check deselects.
SLOW_REASONS = ("install", "cluster", "paper", "subprocess", "budget", "browser")


def pytest_collection_modifyitems(items):
    for item in items:
        if any(item.get_closest_marker(reason) for reason in SLOW_REASONS):
            item.add_marker(pytest.mark.slow)
