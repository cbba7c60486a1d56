"""With pytest-xdist (-n) every worker is a process of its own: numba's threads in each would
share the same cores, so a worker runs its kernels on one thread.

Under --dist loadgroup (the README's test command) the workers take a group of tests at a time:
each module's quick tests are one group (they share its module fixtures), and each slow test is
one on its own unless it names a group (the slow tests sharing a module fixture). xdist hands
out the largest groups first, so the module groups run before the slow tests; among groups of
one test, collection order decides, and the slow ones are put first there."""

import os

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["NUMBA_NUM_THREADS"] = "1"


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("slow") is None and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # stable: slow first, each in its order
