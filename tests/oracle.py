"""A slow, plainly written simulation of one run, to check the compiled kernel against.

It shares no simulation code with telepass: only the scenario, the number of RK4 steps per
period (a configuration choice, `plant_substeps`) and the sensor-noise samples (input data,
`force_noise`) come from the library. Everything is written the way the README and the paper
state it, one sample at a time, in plain Python floats.
"""

from __future__ import annotations

import math

from telepass.scenario import Scenario
from telepass.simulate import force_noise, plant_substeps
from telepass.tdpc import PRESETS

SIGNALS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "F_pas_s", "H",
           "W_m", "W_s", "W_h", "W_e")


def _setpoint(sc: Scenario, t: float) -> tuple[float, float]:
    sp = sc.human.setpoint
    if sp.type == "constant":
        return sp.position, 0.0
    w = 2 * math.pi * sp.frequency
    return (sp.offset + sp.amplitude * math.sin(w * t + sp.phase),
            sp.amplitude * w * math.cos(w * t + sp.phase))


def _stiffness(sc: Scenario, t: float) -> float:
    stiffness = sc.environment.segments[0].stiffness
    for seg in sc.environment.segments:
        if seg.start <= t:
            stiffness = seg.stiffness
    return stiffness


def _forces(sc: Scenario, t, q_m, v_m, q_s, v_s):
    x_d, xdot_d = _setpoint(sc, t)
    F_h = sc.human.stiffness * (x_d - q_m) + sc.human.damping * (xdot_d - v_m)
    env = sc.environment
    F_e = 0.0
    if q_s < env.wall_position:
        F_e = max(0.0, _stiffness(sc, t) * (env.wall_position - q_s) - env.damping * v_s)
    return F_h, F_e


def _rates(sc, t, state, F_m, F_s):
    q_m, v_m, q_s, v_s = state[:4]
    F_h, F_e = _forces(sc, t, q_m, v_m, q_s, v_s)
    a_m = (F_h + F_m - sc.master.damping * v_m) / sc.master.mass  # eq. (1)
    a_s = (F_e + F_s - sc.slave.damping * v_s) / sc.slave.mass
    return [v_m, a_m, v_s, a_s, F_m * v_m, F_s * v_s, F_h * v_m, F_e * v_s]


def _step(state, rates, dt):
    return [x + dt * d for x, d in zip(state, rates, strict=True)]


def _rk4(sc, k, T, n_sub, state, F_m, F_s):
    h = T / n_sub
    for j in range(n_sub):
        t = (k + j / n_sub) * T
        k1 = _rates(sc, t, state, F_m, F_s)
        k2 = _rates(sc, t + 0.5 * h, _step(state, k1, 0.5 * h), F_m, F_s)
        k3 = _rates(sc, t + 0.5 * h, _step(state, k2, 0.5 * h), F_m, F_s)
        k4 = _rates(sc, t + h, _step(state, k3, h), F_m, F_s)
        state = [x + h / 6 * (a + 2 * b + 2 * c + d)
                 for x, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)]
    return state


def _option(sc: Scenario, preset: str, key: str):
    value = getattr(sc.tdpc, key)
    return PRESETS[preset][key] if value is None or preset == "none" else value


def simulate_slowly(sc: Scenario, preset: str) -> dict[str, list[float]]:
    """The run as {signal: values}, up to the first insane state (as the kernel stops)."""
    T = 1.0 / sc.sample_rate
    n_sub = plant_substeps(sc)
    noise = force_noise(sc)
    c = sc.controller
    mu, lam = c.position_scale, c.force_scale
    enabled = PRESETS[preset]["enabled"]
    dynamics = _option(sc, preset, "device_dynamics")
    diss = {"m": _option(sc, preset, "master_dissipation"),
            "s": _option(sc, preset, "slave_dissipation")}
    scale = lam / mu if _option(sc, preset, "energy_scaling") else 1.0
    masses = {"m": sc.master.mass, "s": sc.slave.mass}
    if sc.tdpc.max_damping is None:
        d_max = {p: M * sc.sample_rate for p, M in masses.items()}  # half of 2 M / T
    elif sc.tdpc.max_damping == "none":
        d_max = {"m": math.inf, "s": math.inf}
    else:
        d_max = {"m": sc.tdpc.max_damping, "s": sc.tdpc.max_damping}
    res = sc.sensors.position_resolution
    limit = sc.actuators.max_force or math.inf

    def encoder(q):
        return res * round(q / res) if res > 0 else q

    def damping(H, port):
        return min(-sc.tdpc.alpha * H, d_max[port]) if H < 0 else 0.0  # eq. (16)

    state = [sc.master.initial_position, 0.0, sc.slave.initial_position, 0.0, 0.0, 0.0, 0.0, 0.0]
    out: dict[str, list[float]] = {name: [] for name in SIGNALS}
    H = 0.0
    prev_q = {"m": encoder(state[0]), "s": encoder(state[2])}
    prev_v = {"m": 0.0, "s": 0.0}
    held = {"m": 0.0, "s": 0.0}
    for k in range(sc.n_samples + 1):
        q_m, v_m, q_s, v_s = state[:4]
        if not all(math.isfinite(x) and abs(x) <= 10.0 for x in (q_m, q_s, v_m, v_s)):
            break
        F_h, F_e = _forces(sc, k / sc.sample_rate, q_m, v_m, q_s, v_s)
        q = {"m": encoder(q_m), "s": encoder(q_s)}
        Fe_meas = F_e + sc.sensors.force_bias + (noise[1, k] if noise.shape[1] else 0.0)
        if sc.sensors.velocity == "measured":
            v = {"m": v_m, "s": v_s}
        else:
            v = {p: (q[p] - prev_q[p]) * sc.sample_rate if k > 0 else 0.0 for p in q}
        if enabled and k > 0:
            side, dR = {}, {}
            for p in ("m", "s"):
                dq = q[p] - prev_q[p]
                side[p] = -held[p] * dq  # eq. (7)
                if dynamics:  # eq. (11)
                    side[p] += (0.5 * masses[p] * v[p] * v[p]
                                - 0.5 * masses[p] * prev_v[p] * prev_v[p])
                B = sc.master.damping if p == "m" else sc.slave.damping
                dR[p] = B * dq * dq / T  # eq. (12)
                if diss[p] == "always":
                    side[p] += dR[p]
            H_new = H + side["m"] + scale * side["s"]  # eq. (8), (10), (15)
            if H_new < 0:
                if diss["m"] == "when-negative":
                    H_new += dR["m"]
                if diss["s"] == "when-negative":
                    H_new += scale * dR["s"]
            H = H_new
        # eq. (2) multiplied out, term by term in the order of the measurements: a closed
        # loop with a high-gain damper amplifies even a different rounding of one product.
        F_s = c.kp * mu * q["m"] - c.kp * q["s"] - c.kv * v["s"]
        if c.type == "position-force":
            F_m = lam * Fe_meas
        else:  # F_m = -lam F_s
            F_m = -lam * (c.kp * mu) * q["m"] + lam * c.kp * q["s"] + lam * c.kv * v["s"]
        F_pas = -damping(H, "m") * v["m"] if enabled else 0.0
        both = enabled and sc.tdpc.damper_location == "both"
        F_pas_s = -damping(H, "s") * v["s"] if both else 0.0
        for name, value in zip(SIGNALS, (q_m, q_s, v_m, v_s, F_h, F_m, F_s, F_e, F_pas, F_pas_s,
                                         H, *state[4:]), strict=True):
            out[name].append(value)
        prev_q, prev_v = q, v
        held = {"m": max(-limit, min(limit, F_m + F_pas)),
                "s": max(-limit, min(limit, F_s + F_pas_s))}
        if k < sc.n_samples:
            state = _rk4(sc, k, T, n_sub, state, held["m"], held["s"])
    return out
