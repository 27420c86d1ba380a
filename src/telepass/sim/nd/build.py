"""Scenario (dof = 2 or 3) -> the n-DOF sites, channel and plant -> compiled loop -> `Result`.

The sites' parameters are the 1-DOF `telepass.sim.sites.site_parameters`' on every axis
(nd-spec.md "Sites"), with these n-DOF choices, stated:

- the dampers' limit `max_damping` (default M / T) and the per-port master's harvest cap
  (`ports.harvest_balance`) take the device's smallest mass (its least diagonal entry, or
  for a full inertia its least eigenvalue: `telepass.sim.nd.plant.smallest_mass`): the
  sampled-data limit 2 M / T of a damper along any direction;
- the actuator limit: the device's own per-axis `max_force` and / or `max_force_norm` given
  explicitly, else `actuators.max_force` on every axis, else the device model's norm;
- `tdpc.energy = "per-axis"` is refused (ScenarioError naming the key) where the controller
  (`controllers.gains_nd.couples`) or a device's inertia couples the axes: per-axis energy
  has no meaning where energy moves between axes;
- state-space controllers are refused (`controller.type`): their n-DOF state is not built.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.errors import ScenarioError
from telepass.sim.nd import N_AXES


def _padded(values, fill: float = 0.0) -> tuple[float, ...]:
    out = [fill] * N_AXES
    out[:len(values)] = [float(v) for v in values]
    return tuple(out)


def _limits(scenario, site: str) -> tuple[tuple[float, ...], float]:
    """(per-axis limit, norm limit) of the `site` actuator, N (inf: none)."""
    from telepass.config.devices import device_axes

    device, axes = getattr(scenario, site), device_axes(scenario, site)
    per_axis = axes.max_force
    norm = (device.max_force_norm if "max_force_norm" not in device._filled else None)
    if per_axis is None and norm is None:
        if scenario.actuators.max_force is not None:
            per_axis = [float(scenario.actuators.max_force)] * scenario.dof
        else:
            norm = device.max_force_norm  # the model's, or None
    return (_padded([] if per_axis is None else per_axis, math.inf),
            math.inf if norm is None else float(norm))


def _scalar_masses(scenario):
    """`scenario` with each device's mass its smallest (`plant.smallest_mass`): the form the
    1-DOF preset rules (`max_damping`, `tank_damping`) read."""
    from telepass.config.devices import device_axes
    from telepass.sim.nd.plant import smallest_mass

    update = {site: getattr(scenario, site).model_copy(
        update={"mass": smallest_mass(device_axes(scenario, site))})
        for site in ("master", "slave")}
    return scenario.model_copy(update=update)


def _refuse_coupled(scenario, options) -> None:
    from telepass.config.devices import device_axes
    from telepass.controllers.gains_nd import couples

    if options.energy != "per-axis":
        return
    source = f"scenario '{scenario.name}'"
    why = couples(scenario)
    if why is not None:
        raise ScenarioError(source, "tdpc.energy", f"'per-axis' needs axes that do not "
                            f"exchange energy; {why} (use 'total')")
    for site in ("master", "slave"):
        M = device_axes(scenario, site).inertia
        if np.any(M != np.diag(np.diag(M))):
            raise ScenarioError(source, "tdpc.energy", f"'per-axis' needs axes that do not "
                                f"exchange energy; {site}.inertia couples them (use 'total')")


def site_parameters_nd(scenario, options):
    """The master's and the slave's `SiteParamsND` of a dof > 1 scenario run with `options`."""
    from telepass.config.devices import device_axes
    from telepass.config.presets import dissipation_code, energy_scale, max_damping, tank_damping
    from telepass.controllers import registry
    from telepass.controllers.gains import state_space
    from telepass.controllers.gains_nd import block, gain_matrix_nd, sensitivity_nd
    from telepass.sim.nd.plant import smallest_mass
    from telepass.sim.nd.sites import SiteParamsND

    source = f"scenario '{scenario.name}'"
    if state_space(scenario.controller) is not None:
        raise ScenarioError(source, "controller.type", f"{scenario.controller.type!r}: a "
                            f"state-space controller runs with dof = 1 only in this version")
    _refuse_coupled(scenario, options)
    G = gain_matrix_nd(scenario)
    T = 1.0 / float(scenario.sample_rate)
    S = sensitivity_nd(scenario)
    dof = scenario.dof
    refusal = registry.of(scenario.controller).no_per_port
    kind = "per-port" if options.per_port else "two-layer"
    split = options.per_port or options.two_layer
    if split and refusal is not None:
        raise ScenarioError(source, "controller.type",
                            f"{scenario.controller.type!r} has no site split for the {kind} "
                            f"preset {options.preset!r}: {refusal}")
    S_used = S[:dof, :dof]
    if split and (not np.all(np.isfinite(S_used)) or np.linalg.det(S_used) == 0.0):
        raise ScenarioError(source, "controller.type",
                            f"{scenario.controller.type!r} has no site split for the {kind} "
                            f"preset {options.preset!r}: its slave does not follow the master "
                            "on every axis")
    S_inv = np.zeros((N_AXES, N_AXES))
    if split:
        S_inv[:dof, :dof] = np.linalg.inv(S_used)
    scalar = _scalar_masses(scenario)
    scale = energy_scale(options, scenario)
    d_max_m, d_max_s = max_damping(options, scalar)
    # axis i's 1-DOF row: the diagonal of each 3 x 3 block, in `GAIN_ROW` order
    diag = {site: [float(block(G, site, b)[i, i]) for i in range(N_AXES)
                   for b in ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")] for site in (0, 1)}
    # per axis, as `site_parameters` computes the slave's g_qm T + g_vm
    sensitivity = tuple(float(G[N_AXES + i, i] * T + G[N_AXES + i, 2 * N_AXES + i])
                        for i in range(N_AXES))
    common = {
        "per_axis": options.energy == "per-axis", "dof": dof,
        "sample_rate": float(scenario.sample_rate),
        "bias": float(scenario.sensors.force_bias), "noisy": scenario.sensors.force_noise > 0.0,
        "velocity_measured": scenario.sensors.velocity == "measured",
        "tdpc": options.enabled and not options.two_layer,
        "dynamics": options.device_dynamics,
        "diss_m": dissipation_code(options.master_dissipation),
        "diss_s": dissipation_code(options.slave_dissipation),
        "scale": scale, "alpha": float(options.alpha), "per_port": options.per_port,
        "drift_gain": float(options.drift_gain), "two_layer": options.two_layer,
        "tank_floor": float(options.tank_floor), "tank_desired": float(options.tank_desired),
        "tank_max": float(options.tank_max), "transfer_share": float(options.transfer_share),
        "tank_damping": float(tank_damping(options, scalar)) if options.two_layer else 0.0,
        "S": tuple(float(v) for v in S.ravel()), "S_inv": tuple(S_inv.ravel().tolist()),
    }
    sites = []
    for index, site in enumerate(("master", "slave")):
        axes = device_axes(scenario, site)
        M = np.eye(N_AXES)
        M[:dof, :dof] = axes.inertia
        full = bool(np.any(M != np.diag(np.diag(M))))
        if full:
            reach = 0.5 * T * np.linalg.inv(M)
        else:  # per axis as the 1-DOF `command`: 0.5 T / M_ii
            reach = np.diag([0.5 * T / float(M[i, i]) for i in range(N_AXES)])
        damping = _padded(axes.damping)
        max_force, max_force_norm = _limits(scenario, site)
        is_master = index == 0
        sites.append(SiteParamsND(
            is_master=is_master, mass=tuple(float(M[i, i]) for i in range(N_AXES)),
            inertia=tuple(M.ravel().tolist()), full=full, damping=damping,
            resolution=_padded(axes.position_resolution), max_force=max_force,
            max_force_norm=max_force_norm,
            gains=tuple(G[index * N_AXES:(index + 1) * N_AXES].ravel().tolist()),
            axis_gains=tuple(diag[index]),
            max_damping=d_max_m if is_master else d_max_s,
            damper=(options.enabled and not options.two_layer
                    and (is_master or options.damper_location == "both")),
            sensitivity=sensitivity if not is_master else (0.0,) * N_AXES,
            reach=tuple(reach.ravel().tolist()),
            harvest_mass=smallest_mass(axes),
            rx_scale=scale if is_master else (1.0 / scale if scale else math.inf),
            ahead=_ahead(options, scenario, scale, diag[1]) if is_master
            else (0.0,) * N_AXES, **common))
    return sites[0], sites[1]


def _ahead(options, scenario, scale: float, slave_row: list[float]) -> tuple[float, ...]:
    """`ports.harvest_ahead` per axis: s mu_i^2 B_s,i, mu_i = g_qm / -g_qs of axis i's slave
    row (the controller's `position_scale` where g_qs = 0)."""
    from telepass.config.devices import device_axes

    if not options.per_port or options.slave_dissipation != "never":
        return (0.0,) * N_AXES
    B = _padded(device_axes(scenario, "slave").damping)
    out = []
    for i in range(N_AXES):
        g_qm, g_qs = slave_row[6 * i], slave_row[6 * i + 1]
        mu = -g_qm / g_qs if g_qs != 0.0 else scenario.controller.position_scale
        out.append(scale * float(mu) ** 2 * B[i] if i < scenario.dof else 0.0)
    return tuple(out)


def force_noise_nd(scenario) -> np.ndarray:
    """Noise of the two force sensors per axis at every sample, (2, N_AXES, samples), from
    the scenario's seed; (2, N_AXES, 0) without noise."""
    std = scenario.sensors.force_noise
    if std == 0.0:
        return np.zeros((2, N_AXES, 0))
    noise = np.random.default_rng(scenario.seed).normal(0.0, std,
                                                        (2, N_AXES, scenario.n_samples + 1))
    noise[:, scenario.dof:, :] = 0.0  # only the axes that move have a sensor
    return noise


def site_inputs_nd(scenario, options) -> tuple:
    """The arguments of `telepass.sim.nd.loop.run_sites_nd` (all but the output array)."""
    from telepass.sim.budget import check_run_bytes
    from telepass.sim.nd.plant import plant_nd, setpoint_table_nd, substeps_nd
    from telepass.sim.nd.sites import at_rest_nd, initial_state_nd
    from telepass.sim.simulate import channel_tables
    from telepass.sim.sites import quantise

    n_sub = substeps_nd(scenario)
    check_run_bytes(scenario, n_sub)
    master, slave = site_parameters_nd(scenario, options)
    plant = plant_nd(scenario)
    q0 = [tuple(float(quantise(q, r)) for q, r in zip(start, p.resolution, strict=True))
          for start, p in ((plant.q_m0, master), (plant.q_s0, slave))]
    return (master, slave, initial_state_nd(q0[0]), initial_state_nd(q0[1]), at_rest_nd(q0[0]),
            at_rest_nd(q0[1]), plant, setpoint_table_nd(scenario, n_sub),
            force_noise_nd(scenario), *channel_tables(scenario), scenario.n_samples, n_sub)


def simulate_nd(scenario, options):
    """Run a dof > 1 scenario with resolved TDPC `options`: its `Result`, every row of
    `signals_nd.signal_names(dof, per_axis)` by name."""
    from telepass.sim.nd.loop import run_sites_nd
    from telepass.sim.result import Result
    from telepass.sim.signals_nd import signal_names

    inputs = site_inputs_nd(scenario, options)
    names = signal_names(scenario.dof, options.energy == "per-axis")
    out = np.zeros((len(names), scenario.n_samples + 1))
    n_valid = run_sites_nd(*inputs, out)
    return Result.from_kernel(scenario, options, out, n_valid, names)
