import os

import jax
import numpy as np
import pytest

# the CLI makes one CPU device per core (gearjax.cli.use_cpu_cores); under pytest-xdist the
# two workers have the cores already, so CLI subprocesses keep one device and share their
# programs with the in-process tests (tests that want more devices say so)
os.environ.setdefault("JAX_NUM_CPU_DEVICES", "1")
# a program of gearjax's own that cannot be stored (a host callback, a LAPACK QR) fails the
# test that runs it, here and in the CLI subprocesses (gearjax.stored.NotStorableError)
os.environ.setdefault("GEARJAX_STORE_STRICT", "1")

jax.config.update("jax_enable_x64", True)


def pytest_configure(config):
    # the CLI's persistent compilation cache for the tests too: the two workers and the CLI
    # subprocesses compile many of the same programs, and a second run compiles almost nothing
    from gearjax.cli.cache import enable_compilation_cache

    enable_compilation_cache()


@pytest.fixture(scope="module")
def pair():
    """NASA-ART (a test module may define its own ``pair``)."""
    import gearjax

    return gearjax.load_preset("nasa-art").pair


@pytest.fixture(scope="module")
def curve(pair):
    """A realistic single-pair stiffness (potential energy), as a table both codes can read."""
    from gearjax.stiffness import PotentialEnergy

    u = np.linspace(0, float(pair.contact_ratio), 41)
    return u, np.asarray(PotentialEnergy(pair).curve(u))
