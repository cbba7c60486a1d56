"""With pytest-xdist (-n) every worker is a process of its own: numba's threads in each would
share the same cores, so a worker runs its kernels on one thread.

Under --dist loadgroup (the README's test command) the workers take a group of tests at a time:
each module's quick tests are one group (they share its module fixtures), and each slow test is
one on its own unless it names a group (the slow tests sharing a module fixture). With
--no-loadscope-reorder xdist hands the groups out in collection order, which is set here: the
slow tests first, longest first by the seconds their mark states (`slow(seconds=...)`, measured
in the suite; 30 where it states none), then the quick groups, so that the last to start are
the short ones and the workers end together."""

import os

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["NUMBA_NUM_THREADS"] = "1"


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("slow") is None and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    items.sort(key=lambda item: -expected_seconds(item))  # stable: the quick ones keep their order


def expected_seconds(item):
    slow = item.get_closest_marker("slow")
    return 0 if slow is None else slow.kwargs.get("seconds", 30)
