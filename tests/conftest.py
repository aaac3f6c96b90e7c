"""Test-session settings shared by every test module."""

import os

import pytest
from hypothesis import settings

# Property tests check values, not time: a first example that imports a module or builds a unit registry takes
# longer than hypothesis' default 200 ms deadline on a loaded machine. Speed is measured by benchmarks/.
settings.register_profile("vdesign", deadline=None)
settings.load_profile("vdesign")

# The closed loop runs interpreted in the tests (subprocesses inherit it) unless a test sets VDESIGN_COMPILE
# itself, as the tests of the compiled path do (tests/test_codegen.py, tests/test_codegen_cache.py). Both paths
# give the same bytes (tests/test_codegen.py: compiled == interpreted on two rigs); building a loop's C costs a
# test more than the loop's run: a loop structure is 0.1-8 MB of C (the closed-charged EHA of
# studies/eha_cases.toml: 8 MB, minutes of -O2), and every edit of the package is a new cache key
# (vdesign.codegen.structure_key). A VDESIGN_COMPILE set before pytest starts is kept.
os.environ.setdefault("VDESIGN_COMPILE", "never")


def pytest_collection_modifyitems(config, items):
    """Tests that share a module- or session-scoped fixture of this suite run in one xdist worker.

    A fixture is made once per worker: spread over two workers, a module's design or simulation would be made
    twice. ``--dist loadgroup`` (the README's test command) keeps each ``xdist_group`` on one worker; tests without
    such a fixture are spread one by one.
    """
    if not config.pluginmanager.hasplugin("xdist"):  # without xdist (-p no:xdist) the marker is not registered
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        for defs in info.name2fixturedefs.values():
            fixture = defs[-1]
            if fixture.scope in ("module", "package", "session") and fixture.baseid:
                item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))
                break
