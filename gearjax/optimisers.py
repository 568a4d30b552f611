"""The optimisers of gearjax's identifications: Levenberg-Marquardt (one compiled program,
:data:`LM_CHUNK` iterations per call) and L-BFGS or Adam from optax (:data:`OPTAX_CHUNK` per
call), both driven from Python so the progress line (:class:`Progress`) is printed between
calls and no program holds a host callback; and the losses they minimise.

A problem is as :mod:`gearjax.fitting` describes it.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .stored import stored_jit


class Progress:
    """A progress line on stderr while a fit runs: evaluation count and cost, at most twice a
    second (off unless :func:`progress_line` turned it on; the CLI does)."""

    enabled = False
    count = 0
    last = 0.0
    label = "fit"

    @classmethod
    def report(cls, cost, evaluations: int = 1) -> None:
        import sys
        import time

        cls.count += evaluations
        now = time.monotonic()
        if cls.enabled and now - cls.last > 0.5:
            cls.last = now
            print(f"\rgearjax: {cls.label}: evaluation {cls.count}, cost {float(cost):.6g}",
                  end="", file=sys.stderr, flush=True)

    @classmethod
    def done(cls) -> None:
        import sys

        if cls.enabled and cls.count:
            print(f"\rgearjax: {cls.label}: {cls.count} evaluations", file=sys.stderr)
        cls.count, cls.last = 0, 0.0


class progress_line:
    """``with progress_line("fit"): ...`` shows :class:`Progress` for the fits inside."""

    def __init__(self, label: str = "fit"):
        self.label = label

    def __enter__(self):
        Progress.enabled, Progress.label, Progress.count = True, self.label, 0
        return self

    def __exit__(self, *exc):
        Progress.done()
        Progress.enabled = False


def _residuals(y, problem):
    """The residuals at ``y = (theta, phases, offsets)`` (for a caller's own optimiser)."""
    theta, phases, offsets = y
    return problem.residuals(problem.physical(theta), phases, offsets)


LM_CHUNK = 8
"""Levenberg-Marquardt iterations per compiled call (the progress line is printed between
calls, so the program has no host callback and the compilation cache can keep it)."""


def _lm_residuals(problem, nf: int, nt: int):
    """The residuals in ``u = (fitted parameters, phases, offsets / scale_d)``, twice (value
    and auxiliary output of one ``jacfwd`` pass)."""
    idx = jnp.asarray(problem.fit_idx)

    def twice(u):
        r = problem.residuals(problem.start.at[idx].set(u[:nf]), u[nf:nf + nt],
                              u[nf + nt:] * problem.scale_d)
        return r, r

    return twice


@stored_jit(label="the Levenberg-Marquardt fit")
def _lm_iterations(problem, state, until, nf: int, nt: int, rtol, atol):
    """Levenberg-Marquardt iterations from ``state = (v, r, jac_u, lambda, k, done)`` until
    ``k`` reaches ``until`` or it stops (:func:`_levenberg_marquardt`)."""
    twice = _lm_residuals(problem, nf, nt)

    def cond(c):
        return (c[4] < until) & ~c[5]

    def body(c):
        v, r, jac_u, lam, k, _ = c
        jac = jac_u.at[:, :nf].multiply(jnp.exp(v[:nf]))  # d/dtheta = p d/dp
        a, g = jac.T @ jac, jac.T @ r
        d = jnp.maximum(jnp.diag(a), 1e-30)
        step = jnp.where(k == 0, 0.0, -jnp.linalg.solve(a + lam * jnp.diag(d), g))
        v1 = v + step
        u1 = jnp.concatenate([jnp.exp(v1[:nf]), v1[nf:]])
        j1, r1 = jax.jacfwd(twice, has_aux=True)(u1)  # one evaluation
        c0, c1 = 0.5 * r @ r, 0.5 * r1 @ r1
        ok = jnp.isfinite(c1) & jnp.all(jnp.isfinite(j1)) & ((c1 < c0) | (k == 0))
        small = jnp.all(jnp.abs(step) <= atol + rtol * jnp.abs(v))
        done = (k > 0) & ((ok & (small | (c0 - c1 <= rtol * c0))) | (lam > 1e12))
        v, r, jac_u = (jnp.where(ok, new, old) for old, new in ((v, v1), (r, r1),
                                                                 (jac_u, j1)))
        lam = jnp.where(k == 0, lam, jnp.where(ok, lam / 3, lam * 2))
        return v, r, jac_u, lam, k + 1, done

    return jax.lax.while_loop(cond, body, state)


def _levenberg_marquardt(problem, y0, max_steps: int, rtol, atol):
    """Levenberg-Marquardt with Marquardt's diagonal scaling on ``y0 = (theta, phases,
    offsets)``: ``(y, steps, converged, residuals, jacobian)``.

    One compiled program (:func:`_lm_iterations`, called for :data:`LM_CHUNK` iterations at
    a time) with one evaluation site: each iteration forms the residuals and their
    forward-mode Jacobian once, at the trial point (the first iteration at ``y0``), taken in
    the physical parameters (finite where one underflows to 0), and accepts the step if the
    cost falls (then the damping ``lambda`` falls by 3, else it doubles). It stops when an
    accepted step is below ``atol + rtol |y|`` in every entry, or the cost falls by less than
    ``rtol`` of itself, or ``lambda`` passes 1e12 (no descent left at this precision). The
    residuals and the Jacobian at the solution come out, the Jacobian in the physical
    parameters and the nuisances (as :func:`_jacobian`), so the statistics need no second
    program. (optimistix's LM gave the same estimates but compiled twice as long here, and
    the Jacobian for the statistics was a third program: issue 11's cold-fit target.)
    """
    theta0, ph0, off0 = (np.asarray(a, dtype=float) for a in y0)  # (set up in NumPy)
    nf, nt = theta0.size, ph0.size
    scale = float(problem.scale_d)
    v0 = np.concatenate([theta0, ph0, off0 / scale])
    u0 = np.concatenate([np.exp(theta0), ph0, off0 / scale])
    n_res = jax.eval_shape(_lm_residuals(problem, nf, nt), u0)[0].shape[0]
    # JAX arrays, strongly typed, as the loop returns them: one compile for every call
    state = tuple(jnp.asarray(a) for a in (
        v0, np.full(n_res, np.inf), np.zeros((n_res, v0.size)), np.float64(1e-3), np.int32(0),
        np.bool_(False)))
    while True:
        before = int(state[4])
        until = np.int32(min(before + LM_CHUNK, max_steps + 1))
        state = _lm_iterations(problem, state, until, nf, nt, rtol, atol)
        r = np.asarray(state[1])
        Progress.report(0.5 * float(r @ r), int(state[4]) - before)
        if bool(state[5]) or int(state[4]) > max_steps:
            break
    v, jac_u = np.asarray(state[0]), np.array(state[2])
    jac_u[:, nf + nt:] /= scale  # the offsets' columns per metre
    y = (jnp.asarray(v[:nf]), jnp.asarray(v[nf:nf + nt]), jnp.asarray(v[nf + nt:] * scale))
    return y, int(state[4]) - 1, bool(state[5]) and bool(np.isfinite(r @ r)), r, jac_u


HUBER_DELTA = 1.345
"""Huber threshold in noise levels (95 % asymptotic efficiency for Gaussian noise)."""

LOSSES = ("l2", "huber")
OPTIMIZERS = ("lm", "lbfgs", "adam")


def _per_residual_loss(r, huber):
    """``r^2 / 2``, or the Huber loss where ``huber`` (a boolean, may be traced: one compiled
    fit serves both losses; both are finite, so the unused one adds nothing to the
    gradient)."""
    a = jnp.abs(r)
    hub = jnp.where(a <= HUBER_DELTA, 0.5 * r**2, HUBER_DELTA * (a - 0.5 * HUBER_DELTA))
    return jnp.where(huber, hub, 0.5 * r**2)


OPTAX_CHUNK = 16
"""optax iterations per compiled call (as :data:`LM_CHUNK`: the progress line between calls,
no host callback in the program, so the compilation cache keeps it)."""


def _optax_parts(problem, huber, optimizer: str):
    """The objective in ``z = (theta, phases, offsets / scale_d)`` and the optax optimiser."""
    import optax

    def objective(z):
        theta, phases, offsets = z
        r = problem.residuals(problem.physical(theta), phases, offsets * problem.scale_d)
        return jnp.sum(_per_residual_loss(r, huber))

    return objective, optax.lbfgs() if optimizer == "lbfgs" else optax.adam(1e-2)


@stored_jit(label="the optax fit's start")
def _optax_start(z0, optimizer: str):
    """The optimiser's state at ``z0``, flat, each leaf strongly typed as the loop keeps it."""
    _, opt = _optax_parts(None, False, optimizer)
    return [jnp.asarray(x, dtype=jnp.result_type(x)) for x in
            jax.tree_util.tree_leaves(opt.init(z0))]


@stored_jit(label="the optax fit")
def _optax_iterations(problem, z, state, k, g, until, huber, optimizer: str, gtol):
    """optax iterations from ``z`` (its optimiser's flat ``state``, ``k`` steps taken, ``g``
    the last relative gradient) until ``k`` reaches ``until`` or ``g <= gtol``: the same
    ``(z, state, k, g)`` and the last objective value."""
    import optax

    objective, opt = _optax_parts(problem, huber, optimizer)
    state = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(opt.init(z)), state)
    value_and_grad = optax.value_and_grad_from_state(objective)

    def gnorm(grad):
        return jnp.sqrt(sum(jnp.sum(x**2) for x in jax.tree_util.tree_leaves(grad)))

    def step(carry):
        z, state, k, _, _ = carry
        if optimizer == "lbfgs":  # the line search keeps the value and gradient it found
            value, grad = value_and_grad(z, state=state)
            updates, state = opt.update(grad, state, z, value=value, grad=grad,
                                        value_fn=objective)
        else:
            value, grad = jax.value_and_grad(objective)(z)
            updates, state = opt.update(grad, state, z)
        return optax.apply_updates(z, updates), state, k + 1, gnorm(grad) / (1 + value), value

    def more(carry):
        _, _, k, g, _ = carry
        return (k < until) & (g > gtol)

    z, state, k, g, value = jax.lax.while_loop(more, step,
                                               (z, state, k, g, jnp.full_like(g, jnp.inf)))
    return z, jax.tree_util.tree_leaves(state), k, g, value


def _optax_minimise(problem, y0, huber, optimizer: str, max_steps: int, gtol: float):
    """Minimise ``sum loss(residuals)`` with optax from ``y0 = (theta, phases, offsets)``
    (the Huber loss where ``huber``, else least squares), :data:`OPTAX_CHUNK` iterations per
    compiled call, until the relative gradient is at most ``gtol``, ``max_steps`` are taken, or
    an L-BFGS chunk lowers the objective no more (a stall: rounding bounds the gradient; Adam's
    objective is not monotone, so it runs on). Returns
    ``(y, steps, grad_norm)``; the offsets are optimised in units of ``scale_d``."""
    theta, phases, offsets = (np.asarray(a, dtype=float) for a in y0)  # (set up in NumPy)
    scale = float(problem.scale_d)
    z = tuple(jnp.asarray(a) for a in (theta, phases, offsets / scale))
    state = _optax_start(z, optimizer)
    k, g = jnp.asarray(np.int32(0)), jnp.asarray(np.float64(np.inf))
    huber, gtol = np.asarray(huber), np.asarray(gtol, dtype=float)
    best = math.inf
    while True:
        before = int(k)
        until = np.int32(min(before + OPTAX_CHUNK, max_steps))
        z, state, k, g, value = _optax_iterations(problem, z, state, k, g, until, huber,
                                                   optimizer, gtol)
        Progress.report(float(value), int(k) - before)
        stalled = optimizer == "lbfgs" and not float(value) < best
        if int(k) >= max_steps or not float(g) > gtol or stalled:
            break
        best = float(value)
    theta, phases, offsets = z
    return (theta, phases, jnp.asarray(np.asarray(offsets) * scale)), int(k), float(g)
