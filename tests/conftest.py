"""pytest configuration: draw figures off-screen (the notebooks keep their inline backend); a test marked with
why it is slow (install, cluster, paper, subprocess, budget, browser; pyproject.toml) is marked slow too."""
import os
import shutil

import matplotlib
import pytest

matplotlib.use("Agg")

#: The markers that say why a test is slow; each implies ``slow``, which make check deselects.
SLOW_REASONS = ("install", "cluster", "paper", "subprocess", "budget", "browser")


def pytest_collection_modifyitems(items):
    for item in items:
        if any(item.get_closest_marker(reason) for reason in SLOW_REASONS):
            item.add_marker(pytest.mark.slow)


@pytest.fixture
def read_only():
    """A function ``folder -> argv prefix``: a command run behind the prefix sees ``folder`` read-only.

    As root, permission bits do not stop a write, so the prefix runs the command in a mount namespace where
    ``folder`` is bind-mounted read-only (``unshare``; the test is skipped where there is none); otherwise the
    folder's permission bits are cleared and the prefix is empty.  A test whose command fails with "mount" on
    its stderr should skip: the machine has no mount namespaces.
    """
    def prefix(folder) -> list:
        if os.geteuid() == 0:
            if not shutil.which("unshare"):
                pytest.skip("needs unshare to make a read-only folder as root")
            return ["unshare", "-m", "sh", "-c",
                    f'mount --bind "{folder}" "{folder}" && mount -o remount,bind,ro "{folder}" && exec "$0" "$@"']
        for path in [folder, *folder.rglob("*")]:
            path.chmod(0o555 if path.is_dir() else 0o444)
        return []

    return prefix
