"""The store of traced programs (gearjax.stored): a program loaded from disk gives exactly what
the plain trace gives, and calls it cannot key safely are traced as before."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax.stored as stored
from gearjax.dynamics.model import DTEModel
from gearjax.dynamics.periodic import coefficients_jit
from gearjax.dynamics.substeps import make_grid
from gearjax.stiffness import PotentialEnergy, evaluate


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A store in ``tmp_path`` with nothing loaded yet (restored afterwards)."""
    monkeypatch.setattr(stored, "_folder", tmp_path)
    monkeypatch.setattr(stored, "_loaded", {})
    return tmp_path


def _total_stiffness(model, tau):
    return model(tau) if callable(model) else model.pair_stiffness(tau).sum(-1)


_total_stiffness.__module__ = "gearjax.tests_stand_in"  # as if gearjax's own


def _scaled(a, x):
    return a * x


_scaled.__module__ = "gearjax.tests_stand_in"


def _slowly_traced(a, x):
    import time

    time.sleep(0.3)  # while tracing
    return a * x


_slowly_traced.__module__ = "gearjax.tests_stand_in"


def _with_callback(a, x):
    jax.debug.callback(lambda v: None, x)  # a host callback: jax.export refuses it
    return a * x


_with_callback.__module__ = "gearjax.tests_stand_in"


def _same(a, b):
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(b)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        assert np.asarray(x).dtype == np.asarray(y).dtype
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def _from_disk(monkeypatch, call):
    """``call()`` in a run that must load its program (tracing it again fails the test)."""
    stored._loaded.clear()

    def no_trace(*args):
        raise AssertionError("traced again instead of loading the stored program")

    with monkeypatch.context() as m:
        m.setattr(stored, "_export", no_trace)
        return call()


def test_a_stored_program_gives_what_the_trace_gives(pair, store, monkeypatch):
    """Bit for bit, for array results (a stiffness evaluation) and for results that are an
    equinox module (the cycle coefficients): traced and stored, then loaded from disk, against
    the plain ``filter_jit`` with the store off."""
    model = DTEModel(PotentialEnergy(pair))
    grid = make_grid(model, np.array([300.0, 900.0]), 64, None, [0.1], [0.05])
    tau = jnp.linspace(0.0, 1.0, 97)
    calls = {"evaluate": lambda: evaluate(model.stiffness, tau),
             "coefficients": lambda: coefficients_jit(model, grid)}
    before = len(list(store.glob("*.jaxexport")))  # (the model's mean stiffness is one)
    first = {k: f() for k, f in calls.items()}
    assert len(list(store.glob("*.jaxexport"))) == before + 2
    assert len(list(store.glob("*.json"))) == before + 2
    loaded = {k: _from_disk(monkeypatch, f) for k, f in calls.items()}
    with monkeypatch.context() as m:
        m.setattr(stored, "_folder", None)
        plain = {k: f() for k, f in calls.items()}
    for k in calls:
        _same(first[k], plain[k])
        _same(loaded[k], plain[k])
    assert type(loaded["coefficients"]) is type(plain["coefficients"])
    # the results follow their (uncommitted) inputs, as the plain jit's do
    assert not loaded["evaluate"].committed
    # another shape is another program
    evaluate(model.stiffness, tau[:50])
    assert len(list(store.glob("*.jaxexport"))) == before + 3


def test_what_cannot_be_keyed_is_traced(pair, store):
    """A static function (printed by its address), a class of the user's own (its code is not in
    the key), traced inputs (under ``jax.grad``) and a function from outside gearjax run the
    plain ``filter_jit``: nothing is stored, and the results and the gradient are the plain
    ones."""

    class Mine(eqx.Module):  # a user's model: editing it between runs must not go unseen
        k: jax.Array

        def __call__(self, x):
            return self.k * x

    x = jnp.linspace(0.0, 1.0, 7)
    assert stored._key("f", ((lambda y: y, x), {})) is None
    assert stored._key("f", ((Mine(jnp.asarray(2.0)), x), {})) is None
    # a gearjax function with a user's class in its arguments
    sums = stored.stored_jit(_total_stiffness)
    model = PotentialEnergy(pair)
    np.testing.assert_array_equal(sums(Mine(jnp.asarray(2.0)), x), 2.0 * x)
    assert not list(store.iterdir())
    # under jax.grad: traced through, the plain derivative
    grad = jax.grad(lambda t: jnp.sum(sums(model, t)))(x)
    with_plain = jax.grad(lambda t: jnp.sum(model.pair_stiffness(t).sum(-1)))(x)
    np.testing.assert_allclose(grad, with_plain, rtol=1e-12)  # (jit against eager)
    assert not list(store.iterdir())
    # a function from outside gearjax is not stored at all
    outside = stored.stored_jit(lambda t: jnp.sum(t ** 3))
    np.testing.assert_allclose(jax.grad(outside)(x), 3 * x ** 2, rtol=1e-15)
    outside(x)
    assert not list(store.iterdir())
    sums(model, x)  # a concrete call with gearjax's own types is stored
    assert len(list(store.glob("*.jaxexport"))) == 1


def test_a_program_that_cannot_be_stored(store, monkeypatch):
    """A host callback cannot be exported: the plain jit runs (the right result, nothing
    stored), or, with GEARJAX_STORE_STRICT=1 (as in this suite), the call says so."""
    f = stored.stored_jit(_with_callback)
    x = jnp.linspace(0.0, 1.0, 5)
    with pytest.raises(stored.NotStorableError, match="_with_callback.*cannot be stored"):
        f(jnp.asarray(2.0), x)
    monkeypatch.setenv("GEARJAX_STORE_STRICT", "0")
    stored._loaded.clear()
    np.testing.assert_array_equal(f(jnp.asarray(2.0), x), 2.0 * x)
    assert not list(store.glob("*.jaxexport"))


def test_a_damaged_store_is_traced_again(pair, store, monkeypatch):
    """A damaged file (a crash mid-write, another version's bytes) is not trusted: the call is
    traced again and gives the right numbers."""
    tau = jnp.linspace(0.0, 1.0, 33)
    model = PotentialEnergy(pair)
    good = np.asarray(evaluate(model, tau))
    (path,) = store.glob("*.jaxexport")
    path.write_bytes(b"not a program")
    stored._loaded.clear()
    np.testing.assert_array_equal(np.asarray(evaluate(model, tau)), good)
    stored._loaded.clear()
    np.testing.assert_array_equal(np.asarray(_from_disk(monkeypatch,
                                                        lambda: evaluate(model, tau))), good)


def test_threads_share_one_first_call(store, monkeypatch):
    """Two threads that need the same new program at once (the torque study's LTCA beside the
    sweep's) export it once, and both get its results."""
    import threading
    import time

    exports = []
    real = stored._export

    def counted(*args):
        exports.append(args[-1])
        time.sleep(0.2)  # a slow export: the other thread arrives meanwhile
        return real(*args)

    monkeypatch.setattr(stored, "_export", counted)
    fun = stored.stored_jit(_scaled)
    barrier = threading.Barrier(2)
    results = [None, None]

    def work(i):
        barrier.wait()
        results[i] = fun(jnp.asarray(4.0), jnp.linspace(0.0, 1.0, 33))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(exports) == 1
    _same(results[0], results[1])
    np.testing.assert_array_equal(np.asarray(results[0]), 4.0 * np.linspace(0.0, 1.0, 33))


def test_a_slow_first_compile_is_announced(store, monkeypatch):
    """A first call that traces and compiles for longer than ``NOTICE_AFTER`` is announced when
    it passes that time and when it ends; a later call, and a program loaded from the store,
    are not; with the store off (``--no-cache``) a slow first compile is still announced."""
    import time

    notices = []
    real = stored._export

    def slow(*args):
        time.sleep(0.3)
        return real(*args)

    monkeypatch.setattr(stored, "_export", slow)
    monkeypatch.setattr(stored, "NOTICE_AFTER", 0.1)
    monkeypatch.setattr(stored, "_notice", None)
    stored.set_notice(notices.append)
    fun = stored.stored_jit(_scaled, label="the test program")
    x = jnp.linspace(0.0, 1.0, 17)
    np.testing.assert_array_equal(np.asarray(fun(jnp.asarray(2.0), x)), 2.0 * np.asarray(x))
    assert len(notices) == 2
    assert notices[0] == "compiling the test program (first use of these settings and shapes) ..."
    assert notices[1].startswith("compiled the test program in ") and notices[1].endswith(" s")
    fun(jnp.asarray(3.0), x)  # the same program: no notice
    _from_disk(monkeypatch, lambda: fun(jnp.asarray(2.0), x))  # loaded: no notice
    assert len(notices) == 2
    monkeypatch.setattr(stored, "_folder", None)
    monkeypatch.setattr(stored, "_loaded", {})
    stored.stored_jit(_slowly_traced, label="another")(jnp.asarray(2.0), jnp.ones(5))
    assert notices[2:] == ["compiling another (first use of these settings and shapes) ...",
                           notices[3]] and notices[3].startswith("compiled another in ")
    stored.set_notice(None)


def _traced_once_per_shape(a, x):
    _TRACES.append(x.shape)
    return a * jnp.sin(x)


_TRACES: list = []
_traced_once_per_shape.__module__ = "gearjax.tests_stand_in"


@pytest.mark.parametrize("with_store", [True, False])
def test_precompile_leaves_the_call_only_to_run(tmp_path, monkeypatch, with_store):
    """``precompile`` traces (or loads) and compiles; the call after it with arguments of the
    same shapes neither traces nor compiles, and gives what a plain call gives; with the store
    on and off (a library user's script)."""
    from jax._src.dispatch import BACKEND_COMPILE_EVENT

    monkeypatch.setattr(stored, "_folder", tmp_path if with_store else None)
    monkeypatch.setattr(stored, "_loaded", {})
    monkeypatch.setattr(stored, "_notice", None)
    compiles = []

    def listener(event, duration, **_):
        if event == BACKEND_COMPILE_EVENT:
            compiles.append(duration)

    jax.monitoring.register_event_duration_secs_listener(listener)
    _TRACES.clear()
    fun = stored.stored_jit(_traced_once_per_shape)
    a, x = jnp.asarray(1.5), jnp.linspace(0.0, 2.0, 41)
    a, x = jax.block_until_ready((a, x))  # (their own small programs run before the count)
    try:
        assert fun.precompile(a, x) is None
        assert _TRACES == [(41,)] and len(compiles) >= 1
        before = len(compiles)
        got = fun(a, x)
        assert _TRACES == [(41,)] and len(compiles) == before  # ran only
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    np.testing.assert_allclose(np.asarray(got), 1.5 * np.sin(np.linspace(0.0, 2.0, 41)),
                               rtol=1e-15)
    fun(a, jnp.linspace(0.0, 2.0, 9))  # another shape is a first call of its own
    assert _TRACES == [(41,), (9,)]
