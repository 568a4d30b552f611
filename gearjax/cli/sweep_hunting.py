"""``gearjax sweep`` for a gear file with tooth errors: the hunting-period sweep.

Pitch errors, runout or a measured transmission error make the excitation repeat only over the
hunting period; each point is then the exact periodic steady state over that period
(:mod:`gearjax.sweep_hunting`), written to ``sweep_hunting.nc`` with a figure of the shaft orders
and sidebands against speed.
"""

from __future__ import annotations

import sys

from ..errors import GearInputError


def run_hunting(args, pair_file, speeds, mus, zetas, torques, mean, n, explicit_contact,
                log) -> list[str]:
    """The hunting-period sweep; returns the files written."""
    from ..dynamics import DTEModel
    from ..friction import Coulomb
    from ..stiffness.factory import build_stiffness, model_name
    from ..sweep import netcdf_bytes
    from ..sweep_hunting import hunting_sweep
    from ..writing import OutputFolder

    errors = pair_file.tooth_errors()
    for bad, option, value, why in (
            (explicit_contact == "nonlinear", "--contact", "nonlinear", "the linear mesh"),
            (args.dof != "1", "--dof", args.dof, "one degree of freedom"),
            (args.friction_law != "coulomb", "--friction-law", args.friction_law,
             "Coulomb friction")):
        if bad:
            raise GearInputError(option, value, f"the gear file has tooth errors, whose sweep "
                                 f"over the hunting period needs {why}")
    if args.model == "ltca" and len(torques) > 1:
        raise GearInputError("--torque", ",".join(f"{t:g}" for t in torques),
                             "one torque with tooth errors and --stiffness ltca (the LTCA "
                             "depends on the load); run one sweep per torque")
    print("gearjax: note: the gear file has tooth errors: each point is the steady state over "
          "the hunting period (linear mesh)", file=sys.stderr)
    stiffness = build_stiffness(pair_file, args.model, table=args.table, torque=torques[0],
                                mean=mean, form=args.stiffness_form)
    model = DTEModel(stiffness, friction_on_elastic_only=args.friction_on_elastic_only,
                     friction=Coulomb())
    ds = hunting_sweep(model, errors, speeds, mus, zetas, torques, samples_per_cycle=n,
                       progress=not args.quiet)
    with OutputFolder(args.out) as folder:
        folder.add("sweep_hunting.nc", netcdf_bytes(ds))
        folder.add("hunting_orders.png", _figure(ds, pair_file.pair.name,
                                                 model_name(stiffness)))
        files = folder.publish()
    unstable = int((ds["stable"] == 0).sum())
    log(f"points: {ds['dte_ptp_m'].size}, unstable: {unstable}, teeth separate: "
        f"{int(ds['contact_loss'].sum())}, hunting period {ds.attrs['hunting_period_cycles']} "
        "mesh cycles")
    return files


def _figure(ds, name: str, stiffness: str) -> bytes:
    """Peak-to-peak, first shaft orders and larger first-order sidebands against speed."""
    import matplotlib.pyplot as plt

    from ..writing import figure_bytes

    sel = ds.isel(torque=0, damping_ratio=0)
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for mu in sel["mu"].values:
        p = sel.sel(mu=mu)
        axes[0].plot(p.speed_rpm, p.dte_ptp_m * 1e6, label=f"mu = {mu:g}")
        for gear, style in (("pinion", "-"), ("gear", "--")):
            axes[1].semilogy(p.speed_rpm, p[f"{gear}_order_amplitude_m"].sel(shaft_order=1)
                             * 1e6, style, label=f"{gear} shaft order 1, mu = {mu:g}")
            axes[2].semilogy(p.speed_rpm, p[f"{gear}_sideband_m"].sel(mesh_order=1).max("side")
                             * 1e6, style, label=f"{gear}: mesh order 1 -+ 1/z, mu = {mu:g}")
    axes[0].set_ylabel("peak-to-peak DTE (um)")
    axes[0].set_title(f"{name}: over the hunting period ({ds.attrs['hunting_period_cycles']} "
                      f"mesh cycles), torque {float(ds.torque[0]):.4g} N m, zeta = "
                      f"{float(ds.damping_ratio[0]):g}, {stiffness} stiffness", fontsize=9)
    axes[1].set(ylabel="amplitude (um)")
    axes[2].set(ylabel="larger sideband (um)", xlabel="pinion speed (rpm)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return figure_bytes(fig, ".png", 110)
