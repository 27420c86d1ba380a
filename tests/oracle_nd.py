"""A slow, plainly written n-DOF run (dof = 2 or 3), to check the compiled n-DOF kernel against.

Written from /work/shared nd-spec ("The n-DOF run: the shared specification") and the README,
in plain Python floats and lists, one sample at a time, like the 1-DOF `tests.oracle` whose
helpers that are not 1-DOF specific it imports (the presets as the README states them, the
channel's received packets, a segment's stiffness, a preset's option, the 1-DOF gain rows, an
Euler step). Input data taken from the library, as there: the RK4 steps per period
(`substeps_nd` where the kernel has it, else the 1-DOF `plant_substeps` rule), the
force-sensor noise (the seed's draw of shape (2, 3, n_samples + 1)), the channel tables, the
devices resolved onto their axes (`config.devices.device_axes`), a tank's H_d, and an n-D
set-point type other than sine and constant (`sim.setpoints_nd.trajectory`).

The energy channels are groups of axes: under `tdpc.energy = "total"` one group holding every
axis (one observer per port on F . v), under "per-axis" one group per axis. Every passivity
rule is written once, on a group's vectors: on a group of one axis each vector form is the
1-DOF rule with the same operations (|F| = sqrt(F_x F_x) = |F_x| exactly, u = +-1), so the
per-axis run is the 1-DOF run on each axis, as nd-spec asks.

Choices nd-spec leaves open, made here (FINDINGS.md lists them for the kernel's owner):
- a group's scalar mass (the damper's cap d_max = M fs, the harvest's floor, the tank
  damper's cap M fs) is the smallest diagonal mass of its axes (nd-spec: "the smallest
  diagonal mass"; M_xx for an isotropic device), and for a coupled inertia its smallest
  eigenvalue, the lightest direction (as the kernel's `sim.nd.plant.smallest_mass`);
- `lack` adds the group's refused energy and max(sum over axes of closing_energy (or
  drift_energy) - max(margin, 0), 0);
- the refused energy is T (g_F(F) + sigma |F| - g_F(target) - sigma |target|), the terms
  left to right as the 1-DOF oracle writes it;
- the tank damper's mean square speed is the sine's own, 0.5 (A w)^2, on every group (as
  the kernel's `presets.tank_damping` on the scenario);
- an axis's actuator limit: the device's per-axis `max_force`, else its `max_force_norm`
  on the norm, else `actuators.max_force` per axis.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.config.devices import device_axes
from telepass.config.schema import Scenario
from telepass.sim.signals_nd import AXES, PER_AXIS_ENERGY, VECTOR
from tests.oracle import PRESETS, SIGNALS, _option, _received, _rows, _step, _stiffness

CUT_REACH = 2.0  # the README's cut: the force's own effect counted twice
LIMIT = 10.0  # m or m/s, beyond which the run has diverged (as the 1-DOF oracle)


def _dot(a, b) -> float:
    """a . b summed from the first term (x, y, z order)."""
    acc = a[0] * b[0]
    for x, y in zip(a[1:], b[1:], strict=True):
        acc = acc + x * y
    return acc


def _norm(a) -> float:
    return math.sqrt(_dot(a, a))


def _matvec(A, x) -> list[float]:
    return [_dot(row, x) for row in A]


def _sub(A, rows, cols=None) -> list[list[float]]:
    cols = rows if cols is None else cols
    return [[A[i][j] for j in cols] for i in rows]


def _diagonal(A) -> bool:
    return all(A[i][j] == 0.0 for i in range(len(A)) for j in range(len(A)) if i != j)


# ---- the plant: eq. (1) on vectors, the operator, the walls, RK4 ----

def _setpoint_fn(sc: Scenario):
    """t -> (x_d, xdot_d) as lists of dof floats."""
    sp, dof = sc.human.setpoint, sc.dof
    if sp.type in ("sine", "constant"):
        u = [1.0] + [0.0] * (dof - 1) if sp.direction is None else list(sp.direction)
        if sp.type == "constant":
            return lambda t: ([sp.position * ui for ui in u], [0.0 * ui for ui in u])
        w = 2 * math.pi * sp.frequency

        def sine(t):
            x = sp.offset + sp.amplitude * math.sin(w * t + sp.phase)
            v = sp.amplitude * w * math.cos(w * t + sp.phase)
            return [x * ui for ui in u], [v * ui for ui in u]
        return sine
    from telepass.sim.setpoints_nd import trajectory  # input data, as the noise

    def other(t):
        x, v = trajectory(sp, [t], dof)
        return [float(a) for a in x[0]], [float(a) for a in v[0]]
    return other


def _penetration(wall, q) -> tuple[float, list[float]]:
    """(d, outward unit normal) of a further wall at q, as `sim/contact_forces.py` states."""
    if wall.type == "plane":
        return wall.offset - _dot(wall.normal, q), list(wall.normal)
    c = list(wall.centre)
    if wall.type == "box":  # depth below the nearest face, the first axis on a tie
        depths = [h - abs(qi - ci) for h, qi, ci in zip(wall.half_extents, q, c, strict=True)]
        axis = depths.index(min(depths))
        n = [0.0] * len(q)
        n[axis] = -1.0 if q[axis] < c[axis] else 1.0
        return depths[axis], n
    r = _norm([qi - ci for qi, ci in zip(q, c, strict=True)])
    n = [(qi - ci) / r if r > 0 else (1.0 if i == 0 else 0.0)
         for i, (qi, ci) in enumerate(zip(q, c, strict=True))]
    return wall.radius - r, n


def _wall_force(F, n, d, K, B, B_t, mu_c, v_eps, v):
    """Add to F the unilateral spring-damper along n and the friction against v_t."""
    if d <= 0:
        return
    v_n = _dot(n, v)
    F_n = max(0.0, K * d - B * v_n)  # pushes, never pulls
    for i in range(len(F)):
        F[i] += n[i] * F_n
    if B_t == 0.0 and mu_c == 0.0:
        return
    v_t = [vi - v_n * ni for vi, ni in zip(v, n, strict=True)]
    speed = _norm(v_t)
    coulomb = mu_c * F_n * (math.tanh(speed / v_eps) / speed if speed > 0 else 1.0 / v_eps)
    for i in range(len(F)):
        F[i] -= (B_t + coulomb) * v_t[i]


class Plant:
    """The chain's physics on dof-vectors: state [q_m, v_m, q_s, v_s (dof each), W_m, W_s,
    W_h, W_e]."""

    def __init__(self, sc: Scenario):
        self.sc, self.n = sc, sc.dof
        self.dev = {p: device_axes(sc, site) for p, site in (("m", "master"), ("s", "slave"))}
        self.M = {p: [list(map(float, r)) for r in d.inertia] for p, d in self.dev.items()}
        self.B = {p: [float(b) for b in d.damping] for p, d in self.dev.items()}
        self.full = {p: not _diagonal(M) for p, M in self.M.items()}
        self.Minv = {p: np.linalg.inv(np.array(M)).tolist() for p, M in self.M.items()}
        self.setpoint = _setpoint_fn(sc)
        env = sc.environment
        self.normal = list(env.wall_normal)

    def forces(self, t, q_m, v_m, q_s, v_s):
        sc, env = self.sc, self.sc.environment
        x_d, xdot_d = self.setpoint(t)
        K_h, B_h = sc.human.stiffness, sc.human.damping
        F_h = [K_h * (x - q) + B_h * (xd - v)
               for x, q, xd, v in zip(x_d, q_m, xdot_d, v_m, strict=True)]
        F_e = [0.0] * self.n
        d = env.wall_position - _dot(self.normal, q_s)  # the paper wall along its normal
        _wall_force(F_e, self.normal, d, _stiffness(env.segments, t), env.damping, 0.0, 0.0,
                    1.0, v_s)
        for wall in env.walls:
            d, n = _penetration(wall, q_s)
            _wall_force(F_e, n, d, _stiffness(wall.schedule(), t), wall.damping,
                        wall.friction_viscous, wall.friction_coulomb, wall.friction_velocity,
                        v_s)
        return F_h, F_e

    def _accel(self, p, F_ext, F_act, v):
        net = [fe + fa - b * vi for fe, fa, b, vi in zip(F_ext, F_act, self.B[p], v, strict=True)]
        if self.full[p]:
            return _matvec(self.Minv[p], net)
        return [f / self.M[p][i][i] for i, f in enumerate(net)]  # eq. (1), divided per axis

    def rates(self, t, state, F_m, F_s):
        n = self.n
        q_m, v_m, q_s, v_s = (state[i * n:(i + 1) * n] for i in range(4))
        F_h, F_e = self.forces(t, q_m, v_m, q_s, v_s)
        a_m, a_s = self._accel("m", F_h, F_m, v_m), self._accel("s", F_e, F_s, v_s)
        return [*v_m, *a_m, *v_s, *a_s, _dot(F_m, v_m), _dot(F_s, v_s), _dot(F_h, v_m),
                _dot(F_e, v_s)]

    def rk4(self, k, T, n_sub, state, F_m, F_s):
        h = T / n_sub
        for j in range(n_sub):
            t = (k + j / n_sub) * T
            k1 = self.rates(t, state, F_m, F_s)
            k2 = self.rates(t + 0.5 * h, _step(state, k1, 0.5 * h), F_m, F_s)
            k3 = self.rates(t + 0.5 * h, _step(state, k2, 0.5 * h), F_m, F_s)
            k4 = self.rates(t + h, _step(state, k3, h), F_m, F_s)
            state = [x + h / 6 * (a + 2 * b + 2 * c + d)
                     for x, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)]
        return state


def _substeps(sc: Scenario) -> int:
    try:
        from telepass.sim.nd.plant import substeps_nd
    except ImportError:  # before the n-DOF plant: the 1-DOF rule on the lightest axis
        from telepass.sim.simulate import plant_substeps
        light = {site: getattr(sc, site).model_copy(update={
            "mass": float(min(np.diag(device_axes(sc, site).inertia))), "inertia": None,
            "damping": float(max(device_axes(sc, site).damping))}) for site in ("master", "slave")}
        return plant_substeps(sc.model_copy(update=light))
    return substeps_nd(sc)


def _noise(sc: Scenario, n: int) -> list[list[list[float]]]:
    """[site][axis][sample]: nd-spec's draw, zeros without noise."""
    std = sc.sensors.force_noise
    if std == 0.0:
        return [[[0.0] * (sc.n_samples + 1) for _ in range(n)] for _ in range(2)]
    drawn = np.random.default_rng(sc.seed).normal(0.0, std, (2, 3, sc.n_samples + 1))
    return drawn[:, :n, :].tolist()


# ---- the controller: the 6 x 18 gain rows on the site's view ----

def _polar(P) -> tuple[np.ndarray, np.ndarray]:
    """P = R S, R orthogonal, S symmetric positive definite (from P's SVD U W V^T: R = U V^T,
    S = V W V^T); set-up only."""
    U, W, Vt = np.linalg.svd(np.array(P, dtype=float))
    return U @ Vt, Vt.T @ np.diag(W) @ Vt


def gain_rows(sc: Scenario) -> dict[str, list[list[float]]]:
    """{"m": rows F_m per axis, "s": rows F_s}; columns (q_m, q_s, v_m, v_s, F_h, F_e) each
    over dof axes: the 1-DOF rows (`tests.oracle._rows`) on each axis with that axis's kp, kv,
    lam, mu. A position-scale matrix P = R S is the README's frame map (F_s = Kp (P q_m - q_s)
    - Kv v_s, F_m = lam R^T F_e): the rows at mu = 1, the master's q_m, v_m entering through
    P, its F_h through R, the master's row leaving through R^T."""
    c, n = sc.controller, sc.dof
    if c.type == "state-space":
        raise ValueError("controller.type: state-space is not in the n-DOF oracle")
    if c.type == "gain-matrix" and len(c.gains) == 2 * n:
        return {"m": [list(r) for r in c.gains[:n]], "s": [list(r) for r in c.gains[n:]]}

    def axis(key, i):
        v = getattr(c, key)
        return v[i] if isinstance(v, list) and not isinstance(v[0], list) else v
    matrix = isinstance(c.position_scale, list) and isinstance(c.position_scale[0], list)
    out = {"m": [[0.0] * (6 * n) for _ in range(n)], "s": [[0.0] * (6 * n) for _ in range(n)]}
    for i in range(n):
        one = c.model_copy(update={"kp": axis("kp", i), "kv": axis("kv", i),
                                   "force_scale": axis("force_scale", i),
                                   "position_scale": 1.0 if matrix else axis("position_scale", i)})
        for p, row in zip(("m", "s"), _rows(one), strict=True):
            for b, g in enumerate(row):
                out[p][i][b * n + i] = g
    if not matrix:
        return out
    P = np.array(c.position_scale, dtype=float)
    R, _ = _polar(P)
    into = np.eye(6 * n)  # the columns: q_m and v_m through P, F_h through R
    for b, A in ((0, P), (2, P), (4, R)):
        into[b * n:(b + 1) * n, b * n:(b + 1) * n] = A
    m = R.T @ np.array(out["m"]) @ into
    return {"m": m.tolist(), "s": (np.array(out["s"]) @ into).tolist()}


def energy_weight(sc: Scenario) -> float:
    """Eq. (15)'s one weight of the slave's power: lam / mu, per axis the same (lam_i / mu_i),
    lam / s for a position scale s R; ValueError where the axes' weights differ."""
    c, n = sc.controller, sc.dof
    lam = c.force_scale if isinstance(c.force_scale, list) else [c.force_scale] * n
    mu = c.position_scale
    if isinstance(mu, list) and isinstance(mu[0], list):
        w = [x / float(s) for x in lam for s in np.linalg.eigvalsh(_polar(mu)[1])]
    else:
        w = [x / m for x, m in zip(lam, mu if isinstance(mu, list) else [mu] * n, strict=True)]
    if max(w) - min(w) > 1e-12 * max(w):
        raise ValueError("controller.position_scale: lam / mu differs between the axes")
    return w[0]


def _apply(row, view, n) -> float:
    """nd-spec's order: (((G_qm q_m + G_qs q_s) + G_vm v_m) + G_vs v_s) + (G_Fh F_h + G_Fe F_e),
    each block's product summed x, y, z."""
    blk = [_dot(row[b * n:(b + 1) * n], view[b]) for b in range(6)]
    return blk[0] + blk[1] + blk[2] + blk[3] + (blk[4] + blk[5])


def _couples(sc, rows, plant) -> str | None:
    """What moves energy between axes (per-axis energy is refused then), or None."""
    n = sc.dof
    for p in ("m", "s"):
        for b in range(6):
            if not _diagonal([r[b * n:(b + 1) * n] for r in rows[p]]):
                return f"controller: a gain block of {p} couples axes"
        if plant.full[p]:
            return f"{'master' if p == 'm' else 'slave'}.inertia: not diagonal"
    return None


# ---- the passivity controllers on a group's vectors ----

def _root(a, c, allowed) -> float:
    """The positive root of a x^2 + c x - allowed, without cancellation."""
    root = math.sqrt(c * c + 4.0 * a * allowed)
    if c >= 0:
        return 2.0 * allowed / (c + root) if c + root > 0 else 0.0
    return (-c + root) / (2.0 * a)


def _bound(F, b, R, sigma) -> float:
    """g(F) = F . b + CUT_REACH F^T R F + sigma |F|, per axis F_i (b_i + CUT (R F)_i)."""
    RF = _matvec(R, F)
    return _dot(F, [bi + CUT_REACH * ri for bi, ri in zip(b, RF, strict=True)]) + sigma * _norm(F)


def fit_vec(F, v_next, T, margin, F_before, R, sigma) -> list[float]:
    """nd-spec's vector cut: F if its predicted output bound g(F) <= max(margin, 0) / T, else
    F scaled towards 0 along its own direction to the bound's positive root."""
    allowed = max(margin, 0.0) / T
    b = [v - rf for v, rf in zip(v_next, _matvec(R, F_before), strict=True)]
    if _bound(F, b, R, sigma) <= allowed:
        return list(F)
    size = _norm(F)
    u = [f / size for f in F]
    a_u = CUT_REACH * _dot(u, _matvec(R, u))
    scale = min(size, _root(a_u, _dot(u, b) + sigma, allowed))
    return [scale * ui for ui in u]


def _refusal(F, target, b, R, sigma, T) -> float:
    """T (g(F) - g(target)), the terms left to right as the 1-DOF oracle writes it."""
    def part(x):
        return _dot(x, [bi + CUT_REACH * ri for bi, ri in zip(b, _matvec(R, x), strict=True)])
    return T * (part(F) + sigma * _norm(F) - part(target) - sigma * _norm(target))


def simulate_slowly_nd(sc: Scenario, preset: str, energy: str | None = None
                       ) -> dict[str, list[float]]:
    """The run as {signal: values} (`telepass.sim.signals_nd.signal_names` rows), up to the
    first insane state. `energy`: "total" or "per-axis", default the scenario's."""
    energy = energy or sc.tdpc.energy
    n, T, fs = sc.dof, 1.0 / sc.sample_rate, sc.sample_rate
    plant = Plant(sc)
    rows = gain_rows(sc)
    if energy == "per-axis" and (why := _couples(sc, rows, plant)):
        raise ValueError(f"tdpc.energy: per-axis, but {why}")
    groups = [list(range(n))] if energy == "total" else [[i] for i in range(n)]
    G = range(len(groups))
    n_sub, noise, channel = _substeps(sc), _noise(sc, n), _received(sc)
    enabled = PRESETS[preset]["enabled"]
    per_port = enabled and PRESETS[preset]["balance"] == "per-port"
    two_layer = enabled and PRESETS[preset]["balance"] == "two-layer"
    dynamics = _option(sc, preset, "device_dynamics")
    diss = {"m": _option(sc, preset, "master_dissipation"),
            "s": _option(sc, preset, "slave_dissipation")}
    scale = energy_weight(sc) if _option(sc, preset, "energy_scaling") else 1.0
    rx_scale = {"m": scale, "s": 1.0 / scale}
    M, B = plant.M, plant.B
    # per group: the scalar mass, the reach R = 0.5 T M^-1 on its axes
    mass = {p: [float(np.linalg.eigvalsh(np.array(M[p]))[0]) if plant.full[p]
                else min(M[p][i][i] for i in g) for g in groups] for p in M}
    reach = {p: [_sub([[0.5 * T * x for x in r] for r in plant.Minv[p]], g) if plant.full[p]
                 else [[T / (2.0 * M[p][i][i]) if i == j else 0.0 for j in g] for i in g]
                 for g in groups] for p in M}
    if sc.tdpc.max_damping is None:
        d_max = {p: [m_ * fs for m_ in mass[p]] for p in M}  # half of 2 M / T
    elif sc.tdpc.max_damping == "none":
        d_max = {p: [math.inf] * len(groups) for p in M}
    else:
        d_max = {p: [sc.tdpc.max_damping] * len(groups) for p in M}
    tk = sc.tdpc
    H_d, H_max = tk.tank_levels
    tk_damping = []
    for gi in G:
        M_T = mass["m"][gi] * fs
        if tk.tank_damping is not None:
            tk_damping.append(tk.tank_damping)
            continue
        sp = sc.human.setpoint
        ms = 0.0
        if sp.type == "sine":  # the set-point's own speed, on every group
            ms = 0.5 * (sp.amplitude * 2 * math.pi * sp.frequency) ** 2
        t_rt = sum(sc.channel.direction(d).delay + sc.channel.direction(d).jitter
                   for d in ("forward", "backward"))
        tk_damping.append(min(M_T, 1.3 * H_d / (ms * t_rt)) if ms * t_rt else M_T)
    res = {p: [float(r) for r in plant.dev[p].position_resolution] for p in M}
    per_axis_limit = {p: (list(d.max_force) if d.max_force is not None else
                          [sc.actuators.max_force or math.inf] * n if d.max_force_norm is None
                          else [math.inf] * n) for p, d in plant.dev.items()}
    norm_limit = {p: d.max_force_norm or math.inf for p, d in plant.dev.items()}

    def encoder(q, r):
        return r * round(q / r) if r > 0 else q

    def damping(H, gi, port):
        return min(-sc.tdpc.alpha * H, d_max[port][gi]) if H < 0 else 0.0  # eq. (16)

    def zeros(x=0.0):
        return {"m": [x] * len(groups), "s": [x] * len(groups)}

    def vec():
        return {"m": [0.0] * n, "s": [0.0] * n}

    q0 = {p: [float(x) for x in plant.dev[p].initial_position] for p in M}
    state = [*q0["m"], *([0.0] * n), *q0["s"], *([0.0] * n), 0.0, 0.0, 0.0, 0.0]
    names = SIGNALS + tuple(f"{s}_{AXES[i]}" for s in VECTOR for i in range(n))
    if energy == "per-axis":
        names += tuple(f"{s}_{AXES[i]}" for s in PER_AXIS_ENERGY for i in range(n))
    out: dict[str, list[float]] = {name: [] for name in names}
    H = zeros()
    prev_q = {p: [encoder(x, r) for x, r in zip(q0[p], res[p], strict=True)] for p in M}
    prev_v, held, before, v_pred, prev_mean = vec(), vec(), vec(), vec(), vec()
    sigma = zeros()
    sent: dict[str, list[dict]] = {"m": [], "s": []}
    holds = {"m": -1, "s": -1}
    empty = [0.0] * len(groups)
    rest = {p: {"q": prev_q[p], "v": [0.0] * n, "F": [0.0] * n, "dH": empty, "dK": empty,
                "dR": empty, "E_in": empty, "E_need": empty, "E_sent": empty} for p in M}
    E_in, E_out, credit, unpaid, received = zeros(), zeros(), zeros(), zeros(), zeros()
    tank, E_sent, E_got = zeros(H_d), zeros(), zeros()
    spilled, drawn, F_tlc = [0.0] * len(groups), [0.0] * len(groups), [0.0] * n
    drift, refused, lack = [0.0] * n, [0.0] * len(groups), [0.0] * len(groups)
    drift_gain = _option(sc, preset, "drift_gain") if per_port else 0.0
    S = [[rows["s"][i][j] * T + rows["s"][i][2 * n + j] for j in range(n)] for i in range(n)]
    S_inv = np.linalg.inv(np.array(S)).tolist() if per_port and not _diagonal(S) else None
    for k in range(sc.n_samples + 1):
        q_m, v_m, q_s, v_s = (state[i * n:(i + 1) * n] for i in range(4))
        if not all(math.isfinite(x) and abs(x) <= LIMIT for x in state[:4 * n]):
            break
        F_h, F_e = plant.forces(k * T, q_m, v_m, q_s, v_s)
        q = {p: [encoder(x, r) for x, r in zip(x_, res[p], strict=True)]
             for p, x_ in (("m", q_m), ("s", q_s))}
        bias = sc.sensors.force_bias
        F_meas = {p: [f + bias + noise[j][i][k] for i, f in enumerate(F)]
                  for j, (p, F) in enumerate((("m", F_h), ("s", F_e)))}
        if sc.sensors.velocity == "measured":
            v = {"m": list(v_m), "s": list(v_s)}
        else:
            v = {p: [(a - b) * fs if k > 0 else 0.0 for a, b in zip(q[p], prev_q[p], strict=True)]
                 for p in q}
        own = {}
        for p in ("m", "s"):  # sense: eq. (7), (11), (12) per axis, booked per group
            dq = [a - b for a, b in zip(q[p], prev_q[p], strict=True)]
            dH_i = [-h * d for h, d in zip(held[p], dq, strict=True)]
            dK_i = [0.5 * M[p][i][i] * (v[p][i] ** 2 - prev_v[p][i] ** 2) for i in range(n)]
            dR_i = [B[p][i] * dq[i] * dq[i] / T for i in range(n)]
            pkt = {"q": q[p], "v": v[p], "F": F_meas[p], "dH": [], "dK": [], "dR": [],
                   "E_in": [], "E_need": [], "E_sent": []}
            for gi, g in enumerate(groups):
                dH = _sum([dH_i[i] for i in g])
                if plant.full[p]:
                    Mg = _sub(M[p], g)
                    vg, vpg = [v[p][i] for i in g], [prev_v[p][i] for i in g]
                    dK = 0.5 * _dot(vg, _matvec(Mg, vg)) - 0.5 * _dot(vpg, _matvec(Mg, vpg))
                else:
                    dK = _sum([dK_i[i] for i in g])
                if dH > 0:
                    E_in[p][gi] += dH
                E_need = (E_out[p][gi] + max(-dH, 0.0) - credit[p][gi]
                          + (lack[gi] if p == "s" else 0.0))
                if two_layer:
                    E_need = E_got[p][gi] + H_d - tank[p][gi]
                for key, value in (("dH", dH), ("dK", dK), ("dR", _sum([dR_i[i] for i in g])),
                                   ("E_in", E_in[p][gi]), ("E_need", E_need),
                                   ("E_sent", E_sent[p][gi])):
                    pkt[key].append(value)
            own[p] = pkt
            sent[p].append(pkt)
        other = {}
        for p, o, table in (("m", "s", 1), ("s", "m", 0)):
            index = k if channel is None else max(channel[table][k], holds[p])
            if index < 0:
                other[p] = rest[o]
            else:
                got = dict(sent[o][index])
                skipped = range(holds[p] + 1, index + 1)
                for key in ("dH", "dK", "dR"):
                    got[key] = [sum(sent[o][j][key][gi] for j in skipped) for gi in G]
                other[p] = got
            holds[p] = index
        margin = zeros()
        for p in ("m", "s"):  # each port's observer, per group
            for gi in G:
                received[p][gi] = max(received[p][gi], other[p]["E_in"][gi])
                out_energy = max(-own[p]["dH"][gi], 0.0)
                rx = rx_scale[p] * received[p][gi]
                if diss[p] == "always" or (diss[p] == "when-negative" and rx + credit[p][gi]
                                           - E_out[p][gi] - out_energy < 0):
                    credit[p][gi] += own[p]["dR"][gi]
                available = rx + credit[p][gi] - E_out[p][gi]
                unpaid[p][gi] += (out_energy if available <= 0
                                  else max(out_energy - available, 0.0))
                margin[p][gi] = available - out_energy
                E_out[p][gi] += out_energy
        if enabled and not per_port and not two_layer and k > 0:
            for p in ("m", "s"):
                m_, s_ = (own[p], other[p]) if p == "m" else (other[p], own[p])
                for gi in G:
                    side = {}
                    dR = {"m": m_["dR"][gi], "s": s_["dR"][gi]}
                    for port, pkt in (("m", m_), ("s", s_)):
                        side[port] = pkt["dH"][gi] + (pkt["dK"][gi] if dynamics else 0.0)
                        if diss[port] == "always":
                            side[port] += dR[port]
                    H_new = H[p][gi] + side["m"] + scale * side["s"]  # eq. (8), (10), (15)
                    if H_new < 0:
                        if diss["m"] == "when-negative":
                            H_new += dR["m"]
                        if diss["s"] == "when-negative":
                            H_new += scale * dR["s"]
                    H[p][gi] = H_new
        q_rx, v_rx = other["s"]["q"], other["s"]["v"]  # the slave's view of the master
        q_md, v_md, correction = list(q_rx), list(v_rx), [0.0] * n
        if per_port:  # the slave's passivated reference of the master
            correction = [-drift_gain * x for x in drift]
            q_md = [a - (x + T * cc) for a, x, cc in zip(q_rx, drift, correction, strict=True)]
            v_md = [a - cc for a, cc in zip(v_rx, correction, strict=True)]
        m_view = (q["m"], other["m"]["q"], v["m"], other["m"]["v"], F_meas["m"], other["m"]["F"])
        s_view = (q_md, q["s"], v_md, v["s"], other["s"]["F"], F_meas["s"])
        F_m = [_apply(r, m_view, n) for r in rows["m"]]
        F_s = [_apply(r, s_view, n) for r in rows["s"]]
        mean = {p: [(a - b) * fs if k > 0 else 0.0 for a, b in zip(q[p], prev_q[p], strict=True)]
                for p in q}
        for p in ("m", "s"):  # how much the mean velocity predicted for the period erred
            for gi, g in enumerate(groups):
                miss = _norm([mean[p][i] - v_pred[p][i] for i in g])
                sigma[p][gi] = max(2 * miss, sigma[p][gi] * (1.0 - T / 0.1))
        v_next = {p: [2 * a - b for a, b in zip(mean[p], prev_mean[p], strict=True)] for p in q}
        F_pas, F_pas_s = [0.0] * n, [0.0] * n
        H_row = [0.0] * len(groups)
        for gi, g in enumerate(groups):
            def on(x, g=g):
                return [x[i] for i in g]
            Rm, Rs = reach["m"][gi], reach["s"][gi]
            if per_port:
                harvest = own["m"]["E_in"][gi] - scale * other["m"]["E_need"][gi]
                if sc.tdpc.alpha > 0:  # the debt where eq. (16) reaches M / 25 ms
                    harvest = max(harvest, -mass["m"][gi] / (0.025 * sc.tdpc.alpha))
                else:
                    harvest = 0.0
                F_after = []
                for i in g:  # the harvest ahead s mu_i^2 B_s,i where the slave's is not credited
                    g_qm, g_qs = rows["s"][i][i], rows["s"][i][n + i]
                    ahead = (scale * (g_qm / g_qs) ** 2 * B["s"][i]
                             if diss["s"] == "never" and g_qs != 0 else 0.0)
                    d_i = min(damping(harvest, gi, "m") + ahead, d_max["m"][gi])
                    F_after.append(F_m[i] - d_i * v["m"][i])
                fitted = fit_vec(F_after, on(v_next["m"]), T,
                                 margin["m"][gi] * min(1.0, T / 0.02), on(before["m"]), Rm,
                                 sigma["m"][gi])
                target = fit_vec(on(F_s), on(v_next["s"]), T, margin["s"][gi], on(before["s"]),
                                 Rs, sigma["s"][gi])
                b_s = [a - r for a, r in zip(on(v_next["s"]), _matvec(Rs, on(before["s"])),
                                             strict=True)]
                now = _refusal(on(F_s), target, b_s, Rs, sigma["s"][gi], T)
                if target == on(F_s):  # nothing cut: nothing refused
                    now = 0.0
                refused[gi] = (refused[gi] + now if now > 0
                               else max(refused[gi] - max(margin["s"][gi], 0.0), 0.0))
                extra = 0.0
                for i in g:
                    g_qm, k_s = rows["s"][i][i], -rows["s"][i][n + i]
                    if drift_gain > 0 and k_s > 0 and diss["s"] != "never":  # closing the drift
                        x = g_qm * (q_rx[i] - q_md[i]) / k_s
                        extra += 0.5 * (B["s"][i] * drift_gain
                                        + M["s"][i][i] * drift_gain ** 2) * x * x
                    elif drift_gain > 0 and k_s > 0:  # the drift spring's energy
                        F_nom = g_qm * q_rx[i] + rows["s"][i][n + i] * q["s"][i]
                        F_ref = g_qm * q_md[i] + rows["s"][i][n + i] * q["s"][i]
                        extra += max((F_nom ** 2 - F_ref ** 2) / (2 * k_s), 0.0)
                lack[gi] = refused[gi] + (max(extra - max(margin["s"][gi], 0.0), 0.0)
                                          if drift_gain > 0 else 0.0)
                cut = [0.0] * n
                for j, i in enumerate(g):
                    F_pas[i] = fitted[j] - F_m[i]
                    F_pas_s[i] = target[j] - F_s[i]
                    cut[i] = F_s[i] - target[j]
                H_row[gi] = harvest
                for i in g:  # c = S^-1 (F - target), on q_m, v_m
                    correction[i] += (_dot(S_inv[i], cut) if S_inv is not None
                                      else cut[i] / S[i][i])
                    drift[i] += T * correction[i]
            elif two_layer:
                dq_m = [a - b for a, b in zip(q["m"], prev_q["m"], strict=True)]
                drawn[gi] += -_dot(on(F_tlc), on(dq_m))
                for p, F_d, F_out in (("m", F_m, F_pas), ("s", F_s, F_pas_s)):
                    newest = max(E_got[p][gi], other[p]["E_sent"][gi])  # step 1
                    level = tank[p][gi] + (own[p]["dH"][gi] + (newest - E_got[p][gi]))
                    E_got[p][gi] = newest
                    if level > H_max:  # step 3
                        spilled[gi] += level - H_max
                        level = H_max
                    threshold = tk.tank_floor if p == "m" else H_d  # step 4
                    e = tk.transfer_share * (level - threshold) if level > threshold else 0.0
                    if p == "m":
                        e = min(e, max(other["m"]["E_need"][gi] - E_sent["m"][gi], 0.0))
                    tank[p][gi] = level - e
                    E_sent[p][gi] += e
                    d = 0.0
                    if p == "m" and tank[p][gi] < H_d:  # step 6
                        d = min(tk_damping[gi] * (H_d - tank[p][gi]) / H_d, tk_damping[gi])
                    wanted = [F_d[i] - d * v[p][i] for i in g]
                    nxt = [2 * v[p][i] - prev_v[p][i] for i in g]
                    fitted = fit_vec(wanted, nxt, T, tank[p][gi] - tk.tank_floor,
                                     on(before[p]), reach[p][gi], 0.0)  # step 7
                    size = _norm(wanted)
                    for j, i in enumerate(g):
                        if p == "m":
                            F_tlc[i] = (-d * v[p][i] * (_norm(fitted) / size)
                                        if size != 0.0 else 0.0)
                        F_out[i] = fitted[j] - F_d[i]
            elif enabled:
                both = sc.tdpc.damper_location == "both"
                for i in g:
                    F_pas[i] = -damping(H["m"][gi], gi, "m") * v["m"][i]
                    F_pas_s[i] = -damping(H["s"][gi], gi, "s") * v["s"][i] if both else 0.0
                H_row[gi] = H["m"][gi]
        nrm = plant.normal
        vectors = (q_m, q_s, v_m, v_s, F_h, F_m, F_s, F_e, F_pas, F_pas_s)
        scalars = dict(zip(VECTOR, (_dot(nrm, x) for x in vectors), strict=True))
        per_group = {"H": H_row, "E_in_m": E_in["m"], "E_out_m": E_out["m"],
                     "margin_m": margin["m"], "unpaid_m": unpaid["m"], "E_in_s": E_in["s"],
                     "E_out_s": E_out["s"], "margin_s": margin["s"], "unpaid_s": unpaid["s"],
                     "tank_m": tank["m"] if two_layer else empty,
                     "tank_s": tank["s"] if two_layer else empty,
                     "sent_m": E_sent["m"], "sent_s": E_sent["s"], "received_m": E_got["m"],
                     "received_s": E_got["s"], "spilled": spilled, "operator_energy": drawn}
        scalars.update({key: _sum(list(x)) for key, x in per_group.items()})
        scalars.update(zip(("W_m", "W_s", "W_h", "W_e"), state[4 * n:], strict=True))
        for name in SIGNALS:
            out[name].append(scalars[name])
        for s_name, x in zip(VECTOR, vectors, strict=True):
            for i in range(n):
                out[f"{s_name}_{AXES[i]}"].append(x[i])
        if energy == "per-axis":
            for s_name in PER_AXIS_ENERGY:
                for i in range(n):
                    out[f"{s_name}_{AXES[i]}"].append(per_group[s_name][i])
        new_held = {}
        for p, F, P in (("m", F_m, F_pas), ("s", F_s, F_pas_s)):
            lim = per_axis_limit[p]
            h = [max(-lim[i], min(lim[i], F[i] + P[i])) for i in range(n)]
            size = _norm(h)
            if size > norm_limit[p]:
                h = [x * (norm_limit[p] / size) for x in h]
            new_held[p] = h
        for p in ("m", "s"):  # the next period's mean velocity under the held force
            for gi, g in enumerate(groups):
                push = _matvec(reach[p][gi], [new_held[p][i] - before[p][i] for i in g])
                for j, i in enumerate(g):
                    v_pred[p][i] = 2 * mean[p][i] - prev_mean[p][i] + push[j]
        prev_q, prev_v, prev_mean = q, v, mean
        before = held
        held = new_held
        if k < sc.n_samples:
            state = plant.rk4(k, T, n_sub, state, held["m"], held["s"])
    return out


def _sum(xs) -> float:
    """x + y + z from the x term (nd-spec's order)."""
    acc = xs[0]
    for x in xs[1:]:
        acc = acc + x
    return acc


def kernel_rows(sc: Scenario, preset: str) -> dict[str, np.ndarray]:
    """The compiled n-DOF loop's rows by name, without the `Result` and its metrics."""
    from telepass.config.presets import resolve
    from telepass.sim.nd.build import site_inputs_nd
    from telepass.sim.nd.loop import run_sites_nd
    from telepass.sim.signals_nd import signal_names

    options = resolve(sc.tdpc, preset)
    names = signal_names(sc.dof, options.energy == "per-axis")
    out = np.zeros((len(names), sc.n_samples + 1))
    n_valid = run_sites_nd(*site_inputs_nd(sc, options), out)
    return {name: out[i, :n_valid] for i, name in enumerate(names)}


def assert_agrees_nd(sc: Scenario, preset: str, rows: dict | None = None) -> dict:
    """Every row of the compiled n-DOF run of `sc` under `preset` (its `tdpc.energy`) equals
    this oracle's to 1e-9 of the row's scale (at least 1 m, N or J): the 1-DOF oracle's
    tolerance (`tests.oracle.assert_agrees`), the sums over axes of nd-spec being taken in
    the same order on both sides. `rows`: the kernel's (`kernel_rows`), default
    `telepass.simulate(sc, preset).series`. Returns them."""
    import telepass

    fast = telepass.simulate(sc, preset).series if rows is None else rows
    slow = simulate_slowly_nd(sc, preset)
    for name, values in slow.items():
        expected = np.array(values)
        assert len(fast[name]) == len(expected), name
        scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
        np.testing.assert_allclose(np.asarray(fast[name]), expected, rtol=0,
                                   atol=1e-9 * scale, err_msg=name)
    return fast
