"""Post-processing: DTE statistics, mesh-order amplitudes, spectra, per-pair forces."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

from ..errors import GearInputError, check_count
from ..xnp import namespace
from .model import DTEModel, Operating, friction_signs


def dte_statistics(dte: ArrayLike) -> dict[str, Array]:
    """Peak-to-peak, mean and RMS about the mean of DTE samples over the last axis (m)."""
    xp = namespace(dte)  # NumPy for concrete samples: no small XLA programs
    dte = xp.asarray(dte)
    mean = dte.mean(-1)
    return {"ptp": dte.max(-1) - dte.min(-1), "mean": mean,
            "rms": xp.sqrt(xp.mean((dte - mean[..., None]) ** 2, -1))}


def check_orders(orders: int, samples_per_cycle: int) -> None:
    """Refuse a number of mesh orders that is not a whole number >= 1 or that one cycle of
    ``samples_per_cycle`` samples cannot resolve (below its Nyquist order)."""
    check_count("orders", orders)
    if orders >= samples_per_cycle // 2:
        raise GearInputError("orders", orders, f"needs more than {2 * orders} samples per "
                             f"cycle (here {samples_per_cycle})")


def order_amplitudes(dte_cycle: ArrayLike, orders: int = 10) -> Array:
    """Amplitudes (m) of mesh orders ``1 .. orders`` of one periodic cycle of uniform samples.

    ``A_n = 2 |X_n| / M`` with ``X = FFT(delta)``: the amplitude of ``A_n cos(2 pi n tau + p)``.
    """
    xp = namespace(dte_cycle)
    dte_cycle = xp.asarray(dte_cycle)
    m = dte_cycle.shape[-1]
    check_orders(orders, m)
    spec = xp.fft.rfft(dte_cycle, axis=-1)
    return 2 * xp.abs(spec[..., 1:orders + 1]) / m


def spectrum(trace: ArrayLike, dt: float, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of a marched trace: frequencies (Hz), amplitudes (m).

    The mean is removed; a Hann window is amplitude-corrected (its coherent gain is 1/2), so a
    sinusoid falling on a bin shows its amplitude.
    """
    x = np.asarray(trace, dtype=float)
    x = x - x.mean()
    n = x.size
    w = np.hanning(n) if window == "hann" else np.ones(n)
    spec = np.fft.rfft(x * w)
    amp = 2 * np.abs(spec) / w.sum()
    return np.fft.rfftfreq(n, dt), amp


def pair_forces(model: DTEModel, op: Operating, phase: ArrayLike, dte: ArrayLike,
                dte_rate: ArrayLike) -> dict[str, Array]:
    """Per-slot normal loads ``N_j`` (N) and friction forces ``mu mu_j sigma_j N_j`` (N).

    ``N_j = k_j (delta - e_j) + c_j (delta' - e_j')`` with ``c_j = 2 zeta sqrt(m_e/k_bar) k_j``.
    """
    t = model.slot_terms(jnp.asarray(phase))
    k = t["k"]
    c = 2 * op.zeta * jnp.sqrt(model.pair.effective_mass / model.mean_stiffness) * k
    tc = model.pair.mesh_period(op.speed)
    normal = k * (jnp.asarray(dte)[..., None] - t["e"]) + c * (
        jnp.asarray(dte_rate)[..., None] - t["de"] / tc)
    g = friction_signs(model, t, op.speed, op.torque)
    return {"normal": normal, "friction": op.mu * g * normal}


def periodic_hermite(xi, dxi, tau):
    """Periodic cubic Hermite interpolation of samples ``xi``, slopes ``dxi`` at ``k/M``."""
    m = xi.shape[-1]
    x = jnp.mod(tau, 1.0) * m
    i = jnp.floor(x).astype(int) % m
    j = (i + 1) % m
    s = x - jnp.floor(x)
    h = 1.0 / m
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * xi[i] + h10 * h * dxi[i] + h01 * xi[j] + h11 * h * dxi[j]


def sample_steady_state(response, time_s: ArrayLike, mesh_period: float,
                        phase0: float = 0.0) -> Array:
    """A periodic steady state (:class:`PeriodicResponse`) sampled at arbitrary times (m).

    ``delta(t) = delta_ss(t / t_c + phase0)``, by periodic cubic Hermite interpolation of the
    samples and their rates; e.g. to make a synthetic measurement.
    """
    tau = jnp.asarray(time_s) / mesh_period + phase0
    return periodic_hermite(response.dte, response.dte_rate * mesh_period, tau)
