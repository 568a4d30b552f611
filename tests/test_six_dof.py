"""The six-DOF pair: rigid-bearing limit, friction-free OLOA, stiff-bearing OLOA force, the
modes of the mean system, an independent SciPy integration, diffrax marching, gradients."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from helpers import Harmonic, six_dof_reference

from gearjax.dynamics import DTEModel, Operating, periodic_response, rpm
from gearjax.dynamics import six_dof as s6
from gearjax.dynamics.bearings import Bearings, make_bearings
from gearjax.dynamics.six_dof_march import march_6dof, march_histories
from gearjax.errors import GearInputError
from gearjax.stiffness import PairCurve

LBF, IN = 4.4482216152605, 0.0254
TORQUE = 2000 * LBF * IN
M = 64  # samples per cycle


@pytest.fixture(scope="module")
def mesh(pair, curve):
    return DTEModel(PairCurve(pair, *curve))


def bearings(k, ratio=0.05, kx=None):
    return make_bearings([1.18, 1.82], k, kx, damping_ratio=ratio)


def test_rigid_bearings_are_the_single_dof_model(mesh):
    """Rigid supports (k = inf) hold the translations at zero exactly; finite stiff bearings
    approach the single-DOF steady state as 1/k."""
    op = Operating(rpm(6000.0), TORQUE, 0.1, 0.05)
    one = periodic_response(mesh, op, M)
    ref = np.asarray(one.dte)
    ptp = np.ptp(ref)
    model = s6.SixDOFModel(mesh, bearings(np.inf))
    q = 8
    six = s6.periodic_response_6dof(model, op, M, substeps=q)
    one_q = np.asarray(periodic_response(mesh, op, M, substeps=q).dte)
    np.testing.assert_allclose(six.histories["dte_m"], one_q, rtol=0, atol=1e-10 * ptp)
    assert np.max(np.abs(np.asarray(six.histories["dte_m"]) - ref)) < 1e-6 * ptp
    # the rigid supports carry the mesh and friction forces
    h = six.histories
    np.testing.assert_allclose(h["pinion_bearing_loa_n"], h["mesh_force_n"], rtol=1e-12)
    np.testing.assert_allclose(h["pinion_bearing_oloa_n"], -np.asarray(h["friction_force_n"]),
                               rtol=1e-12)
    errors = []
    for k in (1e11, 1e12):
        r = s6.periodic_response_6dof(s6.SixDOFModel(mesh, bearings(k)), op, M)
        errors.append(np.max(np.abs(np.asarray(r.histories["dte_m"]) - ref)) / ptp)
    assert errors[1] < 1e-2 and 7 < errors[0] / errors[1] < 13  # first order in 1/k


def test_no_friction_no_oloa_response(mesh):
    model = s6.SixDOFModel(mesh, bearings(1e8))
    r = s6.periodic_response_6dof(model, Operating(rpm(5000.0), TORQUE, 0.0, 0.05), M)
    for key in ("pinion_bearing_oloa_n", "gear_bearing_oloa_n", "friction_force_n"):
        assert np.all(np.asarray(r.histories[key]) == 0.0)
    assert np.ptp(np.asarray(r.histories["pinion_bearing_loa_n"])) > 100.0  # LOA does respond


def test_stiff_bearings_carry_the_friction_force(mesh):
    """With OLOA bearings far stiffer than the mesh (and damped), the OLOA bearing force on
    the pinion is minus the friction force (their difference is the bearing's brief response
    to each jump of the friction force)."""
    op = Operating(rpm(3000.0), TORQUE, 0.1, 0.05)
    model = s6.SixDOFModel(mesh, bearings(1e8, 0.7, kx=1e12))
    h = s6.periodic_response_6dof(model, op, M).histories
    oloa, fr = np.asarray(h["pinion_bearing_oloa_n"]), np.asarray(h["friction_force_n"])
    # away from the jumps the histories agree closely (at a sample on a jump the friction
    # force is already the new value, the bearing's the old: its state is continuous)
    jumps = np.array(mesh.jump_phases())
    phase = np.arange(M) / M
    far = np.min(np.abs((phase[:, None] - jumps[None] + 0.5) % 1 - 0.5), -1) > 3 / M
    np.testing.assert_allclose(oloa[far], -fr[far], rtol=0, atol=2e-3 * np.ptp(fr))
    gear = np.asarray(h["gear_bearing_oloa_n"])  # the gear's bearing takes the opposite force
    np.testing.assert_allclose(gear[far], fr[far], rtol=0, atol=2e-3 * np.ptp(fr))


def test_modes_of_the_mean_system(pair):
    """Constant stiffness: the cycle map is exp(A t_c), so the multipliers are exp(lambda t_c)
    of the mean system, whose eigenvalues come here from the textbook M, C, K matrices of the
    LOA chain (delta_t, y_1, y_2) and the two OLOA oscillators."""
    k0, zeta = 6e8, 0.03
    mesh = DTEModel(Harmonic(pair, jnp.asarray(k0), jnp.asarray(0.0)))
    m1, m2, k1, k2, kx1, kx2, zb = 1.18, 1.82, 2e8, 3e8, 1.5e8, 4e8, 0.02
    b = make_bearings([m1, m2], [k1, k2], [kx1, kx2], damping_ratio=zb)
    speed = rpm(4000.0)
    r = s6.periodic_response_6dof(s6.SixDOFModel(mesh, b), Operating(speed, TORQUE, 0.0, zeta),
                                  M)
    me = float(pair.effective_mass)
    c = 2 * zeta * math.sqrt(me / k0) * k0
    lvec = np.array([1.0, 1.0, -1.0])
    mass = np.diag([me, m1, m2])
    stiff = k0 * np.outer(lvec, lvec) + np.diag([0, k1, k2])
    damp = c * np.outer(lvec, lvec) + np.diag([0, 2 * zb * math.sqrt(k1 * m1),
                                               2 * zb * math.sqrt(k2 * m2)])
    minv = np.linalg.inv(mass)
    first = np.block([[np.zeros((3, 3)), np.eye(3)], [-minv @ stiff, -minv @ damp]])
    lam = list(np.linalg.eigvals(first))
    for kx, m in ((kx1, m1), (kx2, m2)):
        lam += list(np.linalg.eigvals([[0, 1], [-kx / m, -2 * zb * math.sqrt(kx / m)]]))
    tc = float(pair.mesh_period(speed))
    expected = np.sort_complex(np.exp(np.asarray(lam) * tc))
    got = np.sort_complex(np.asarray(r.multipliers))
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-10)
    # undamped natural frequencies of the LOA chain (generalised symmetric eigenproblem)
    w = np.sqrt(scipy.linalg.eigh(stiff, mass, eigvals_only=True)) / (2 * math.pi)
    assert np.all(w > 0)
    assert float(r.det_phi) == pytest.approx(float(r.det_expected), rel=1e-9)


def test_against_independent_scipy_integration(pair, curve, mesh):
    b = dict(m=[1.18, 1.82], ky=[1.2e8, 0.9e8], kx=[0.8e8, 1.5e8])
    b["cy"] = [2 * 0.1 * math.sqrt(k * m) for k, m in zip(b["ky"], b["m"], strict=True)]
    b["cx"] = [2 * 0.1 * math.sqrt(k * m) for k, m in zip(b["kx"], b["m"], strict=True)]
    speed, mu, zeta = rpm(6000.0), 0.1, 0.1
    model = s6.SixDOFModel(mesh, make_bearings(b["m"], b["ky"], b["kx"],
                                                  damping_loa=b["cy"], damping_oloa=b["cx"]))
    h = s6.periodic_response_6dof(model, Operating(speed, TORQUE, mu, zeta), M).histories
    dte, loa, oloa, fr = six_dof_reference(pair, curve, b, float(speed), TORQUE, mu, zeta,
                                           cycles=100, samples=M)  # slowest mode: 0.8 a cycle
    for got, want in ((h["dte_m"], dte), (h["pinion_bearing_loa_n"], loa),
                      (h["pinion_bearing_oloa_n"], oloa), (h["friction_force_n"], fr)):
        assert np.max(np.abs(np.asarray(got) - want)) < 1e-6 * np.ptp(want)


def test_diffrax_march_settles_on_the_periodic_state(mesh):
    model = s6.SixDOFModel(mesh, bearings(1e8, 0.15))
    op = Operating(rpm(7000.0), TORQUE, 0.1, 0.1)
    h = s6.periodic_response_6dof(model, op, M).histories
    res, y = march_6dof(model, op, cycles=70, samples_per_cycle=M)
    marched = march_histories(model, op, res.phase, y)
    for key in ("dte_m", "pinion_bearing_oloa_n", "gear_bearing_loa_n"):
        last = np.asarray(marched[key])[-M - 1:-1]
        assert np.max(np.abs(last - np.asarray(h[key]))) < 1e-6 * np.ptp(np.asarray(h[key]))


def test_gradients_against_finite_differences(mesh):
    base = bearings(1e8, 0.05)
    grid = s6.make_grid(s6.SixDOFModel(mesh, base), rpm(5000.0), M, None, 0.1, 0.05)
    coef = s6.coefficients_jit(s6.SixDOFModel(mesh, base), grid)

    def outputs(p):
        mu, zeta, kx = p
        b = Bearings(base.mass, base.stiffness_loa, base.stiffness_oloa * kx,
                        base.damping_loa, base.damping_oloa)
        model = s6.SixDOFModel(mesh, b)
        op = Operating(rpm(5000.0), TORQUE, mu, zeta)
        ss = s6.steady_state(model, op, coef)
        h = s6.responses(model, op, coef, ss.x)
        f = h["pinion_bearing_oloa_n"][0]
        return jnp.stack([jnp.abs(jnp.fft.rfft(f)[1]), jnp.std(h["dte_m"][0]),
                          h["mesh_power_loss_w"][0]])

    p0 = jnp.array([0.1, 0.05, 1.0])
    jac = jax.jit(jax.jacfwd(outputs))(p0)
    f = jax.jit(outputs)
    for i in range(3):
        step = 1e-6 * float(p0[i])
        e = jnp.zeros(3).at[i].set(step)
        fd = (f(p0 + e) - f(p0 - e)) / (2 * step)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-5, atol=1e-9 * float(jnp.abs(fd).max()))


def test_bad_bearings_are_refused(mesh):
    with pytest.raises(GearInputError, match="pinion.mass"):
        make_bearings([-1.0, 1.0], 1e8)
    with pytest.raises(GearInputError, match="gear.bearing_stiffness_loa"):
        make_bearings([1.0, 1.0], [1e8, float("nan")])
    with pytest.raises(GearInputError, match="friction_on_elastic_only"):
        s6.SixDOFModel(DTEModel(mesh.stiffness, friction_on_elastic_only=True), bearings(1e8))
    with pytest.raises(GearInputError, match="marching needs finite"):
        march_6dof(s6.SixDOFModel(mesh, bearings(np.inf)),
                      Operating(rpm(5000.0), TORQUE, 0.1, 0.05), cycles=2)


def test_ragged_grid():
    """Every substep of a ragged grid is at most 1/(M q) wide, the jumps are substep edges,
    the zero-width padding sits after each interval's real substeps, and the cycle is
    covered exactly."""
    from gearjax.dynamics.grid import build_grid

    jumps = [0.0, 0.2031, 0.21, 0.7, 0.95]
    for q in (1, 2, 3):
        g = build_grid(jumps, 16, q, ragged=True)
        h, start, count = np.asarray(g.h), np.asarray(g.start), np.asarray(g.count)
        assert np.isclose(h.sum(), 1.0, rtol=0, atol=1e-14)
        assert h.max() <= 1 / (16 * q) + 1e-15
        real = np.arange(h.shape[1])[None] < count[:, None]
        assert np.all(h[real] > 0) and np.all(h[~real] == 0)
        edges = (start + h)[real]
        for j in jumps[1:]:
            assert np.min(np.abs(np.concatenate([start[real], edges]) - j)) < 1e-14
        assert count.min() == q and count.max() > q  # intervals with a jump get more


def test_sweep_speed_groups_match_single_points(mesh):
    """A six-DOF sweep gives each run of speeds the substeps it needs (the bearing and mesh
    modes take fewer substeps per cycle as the speed rises); every group's points equal the
    single-point solution on a fine grid to 1e-6 of the peak-to-peak."""
    from gearjax.sweep import sweep

    b = bearings(1e8)
    speeds = [1000.0, 1500.0, 3000.0, 6000.0, 12000.0]
    ds = sweep(mesh, speeds, [0.1], [0.05], [TORQUE], samples_per_cycle=M, progress=False,
               bearings=b)
    groups = ds.attrs["substeps_by_speed"].split("; ")
    assert len(groups) >= 3, groups
    model = s6.SixDOFModel(mesh, b)
    for s in speeds:
        fine = s6.periodic_response_6dof(model, Operating(rpm(s), TORQUE, 0.1, 0.05), M,
                                         substeps=24).histories
        point = ds.sel(speed_rpm=s, mu=0.1)
        for key in ("dte_m", "pinion_bearing_oloa_n", "gear_bearing_loa_n"):
            ref = np.asarray(fine[key])
            assert np.max(np.abs(point[key].values - ref)) < 1e-6 * np.ptp(ref), (s, key)
