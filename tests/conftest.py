"""Test-session settings shared by every test module."""

from hypothesis import settings

# Property tests check values, not time: a first example that imports a module or builds a unit registry takes
# longer than hypothesis' default 200 ms deadline on a loaded machine. Speed is measured by benchmarks/.
settings.register_profile("vdesign", deadline=None)
settings.load_profile("vdesign")
