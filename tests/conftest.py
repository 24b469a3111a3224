"""pytest configuration: draw figures off-screen (the notebooks keep their inline backend); a test marked with
why it is slow (install, cluster, paper, subprocess, budget, browser; pyproject.toml) is marked slow too; tiny
studies computed once per test process and shared read-only (``tiny_study``)."""
import dataclasses
import hashlib
import os
import pickle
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


def _freeze(result) -> None:
    """Make every array of a study (and of its Validated parts) read-only, in place."""
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        if hasattr(value, "flags"):
            value.flags.writeable = False
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            _freeze(value)


def _fingerprint(result) -> str:
    return hashlib.sha256(pickle.dumps(result)).hexdigest()


@pytest.fixture(scope="session")
def _tiny_studies() -> dict:
    """The studies of ``tiny_study``, by configuration: filled once per test process (one per xdist worker)."""
    return {}


@pytest.fixture
def tiny_study(_tiny_studies):
    """A function ``config -> Study``: ``run_study(config)``, computed once per test process and shared.

    Every test that asks for the same configuration gets the same object, so none may change it: its arrays are
    read-only (a write raises ValueError where it happens), and after the test the study must be bit for bit
    what it was (any other change, an attribute or a dict, fails the test that made it).
    """
    from lagpair.study.protocol import run_study

    used = []

    def study(config):
        if config not in _tiny_studies:
            result = run_study(config)
            _freeze(result)
            _tiny_studies[config] = (result, _fingerprint(result))
        used.append(config)
        return _tiny_studies[config][0]

    yield study
    for config in used:
        result, fingerprint = _tiny_studies[config]
        assert _fingerprint(result) == fingerprint, f"the test changed the shared study of {config}"
