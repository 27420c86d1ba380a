"""What the frequency-domain analysis can compute with, refused up front with the key to blame.

The criteria evaluate the two-port on log grids that span the chain's own rates (sqrt(K/M),
B/M of each device with its controller gains) and a few decades either side. A rate beyond
RATE_RANGE would put the grid where products of impedances overflow or underflow, and the
margins would be NaN or noise; a loop gain mu*lam beyond MAX_MU_LAMBDA (the top of every
mu*lam search) overflows the reflected force. And a slave loop damped less than MIN_DAMPING_RATIO
resonates in a band narrower than double precision resolves in frequency (an undamped one
puts poles on the imaginary axis that no sampled Re Z_in sees). Such a scenario is a
`ScenarioError` naming the field to blame (the one farthest from 1), not a wrong answer or a
traceback. So is, for the sampled model, a channel delay whose packet registers would make
the exact discrete closed loop larger than MAX_REGISTER_STATES (an eigenvalue problem of that
size per pole check).
"""

from __future__ import annotations

import math

from telepass.config.schema import Scenario
from telepass.errors import ScenarioError

RATE_RANGE = (1e-60, 1e60)  # rad/s
MAX_MU_LAMBDA = 1e12
MIN_DAMPING_RATIO = 1e-9  # of the slave's position loop, (B_s + Kv) / (2 sqrt(Kp M_s))
MAX_REGISTER_STATES = 400  # sampled model: P-F 400 samples of round trip (0.4 s at 1 kHz)


def _gain_key(scenario: Scenario) -> str:
    """The key to blame for a gain of a type not built from kp, kv, mu, lam alone."""
    from telepass.controllers import registry

    return registry.of(scenario.controller).gain_key(scenario.controller) or "controller.type"


def _matrix_rates(scenario: Scenario) -> list[tuple[float, dict[str, float]]]:
    """Rates of a gain matrix read entry by entry: sqrt(|G_q| / M) and |G_v| / M of each
    command on each position and velocity, M the commanded device's mass."""
    from telepass.controllers.gains import static_gain

    G = static_gain(scenario.controller)
    key = _gain_key(scenario)
    out = []
    for row, device, name in ((0, scenario.master, "master.mass"),
                              (1, scenario.slave, "slave.mass")):
        for col in range(4):
            g = abs(float(G[row, col]))
            rate = math.sqrt(g / device.mass) if col < 2 else g / device.mass
            out.append((rate, {key: g, name: device.mass}))
    return out


def rates(scenario: Scenario) -> list[tuple[float, dict[str, float]]]:
    """The chain's rates (rad/s), each with the fields it is made of."""
    from telepass.controllers import registry

    m, s, c = scenario.master, scenario.slave, scenario.controller
    mu, lam = c.position_scale, c.force_scale
    kind = registry.of(c)
    if kind.gain_key(c) is not None:  # not built from kp, kv, mu, lam: read the matrix
        return [(m.damping / m.mass, {"master.damping": m.damping, "master.mass": m.mass}),
                (s.damping / s.mass, {"slave.damping": s.damping, "slave.mass": s.mass}),
                *_matrix_rates(scenario)]
    out = [
        (math.sqrt(c.kp / s.mass), {"controller.kp": c.kp, "slave.mass": s.mass}),
        (math.sqrt(c.kp * mu / s.mass), {"controller.kp": c.kp, "controller.position_scale": mu,
                                         "slave.mass": s.mass}),
        ((s.damping + c.kv) / s.mass, {"slave.damping": s.damping, "controller.kv": c.kv,
                                       "slave.mass": s.mass}),
        (m.damping / m.mass, {"master.damping": m.damping, "master.mass": m.mass}),
    ]
    if kind.master_pd:  # F_m = -lam F_s: the slave's PD acts on the master
        out += [
            (math.sqrt(lam * c.kp * mu / m.mass), {"controller.force_scale": lam,
                                                   "controller.kp": c.kp,
                                                   "controller.position_scale": mu,
                                                   "master.mass": m.mass}),
            (lam * c.kv / m.mass, {"controller.force_scale": lam, "controller.kv": c.kv,
                                   "master.mass": m.mass}),
            (lam * mu * c.kv / m.mass, {"controller.force_scale": lam, "controller.kv": c.kv,
                                        "controller.position_scale": mu,
                                        "master.mass": m.mass}),
        ]
    return out


def check_analysable(scenario: Scenario, model: str = "continuous") -> None:
    """Refuse (ScenarioError) a chain the frequency-domain analysis cannot compute with."""
    source = f"scenario '{scenario.name}'"
    _check_operator_force(scenario, source)
    if model == "sampled":
        check_registers(scenario)
    c = scenario.controller
    mu_lambda = c.position_scale * c.force_scale
    if not mu_lambda <= MAX_MU_LAMBDA:
        key = max(("controller.position_scale", "controller.force_scale"),
                  key=lambda k: abs(math.log10(getattr(c, k.split(".")[1]))))
        raise ScenarioError(source, key, f"mu*lam = {mu_lambda:.4g} is beyond what the "
                            f"frequency-domain analysis computes with (at most "
                            f"{MAX_MU_LAMBDA:g})")
    lo, hi = RATE_RANGE
    for rate, fields in rates(scenario):
        if rate == 0.0 or lo <= rate <= hi:
            continue
        nonzero = {k: v for k, v in fields.items() if v != 0.0}
        key = max(nonzero, key=lambda k: abs(math.log10(abs(nonzero[k]))))
        raise ScenarioError(source, key, f"gives the chain a rate of {rate:.4g} rad/s, beyond "
                            f"what the frequency-domain analysis computes with ({lo:g} to "
                            f"{hi:g} rad/s)")
    _check_damping(scenario, source)


def _check_damping(scenario: Scenario, source: str) -> None:
    from telepass.controllers.gains import static_gain

    s, c = scenario.slave, scenario.controller
    G = static_gain(c)
    kp, kv = -float(G[1, 1]), -float(G[1, 3])  # the slave's own loop (c.kp, c.kv built in)
    if kp <= 0.0:  # no position loop: a wall's resonance is swept by the class itself
        return
    zeta = (s.damping + kv) / (2.0 * math.sqrt(kp * s.mass))
    if not (kp == c.kp and kv == c.kv):  # gains not the fields: blame the gains
        if zeta >= MIN_DAMPING_RATIO:
            return
        raise ScenarioError(source, _gain_key(scenario), f"the slave's position loop has a "
                            f"damping ratio of {zeta:.3g}, below {MIN_DAMPING_RATIO:g}: the "
                            "frequency-domain analysis cannot decide passivity there")
    if zeta >= MIN_DAMPING_RATIO:
        return
    if zeta == 0.0:
        raise ScenarioError(source, "controller.kv", "the slave's position loop is undamped "
                            "(slave.damping + controller.kv = 0): its poles sit on the imaginary "
                            "axis, where the frequency-domain analysis cannot decide passivity")
    fields = {"slave.damping": s.damping, "controller.kv": c.kv, "controller.kp": c.kp,
              "slave.mass": s.mass}
    nonzero = {k: v for k, v in fields.items() if v != 0.0}
    key = max(nonzero, key=lambda k: abs(math.log10(nonzero[k])))
    raise ScenarioError(source, key, f"the slave's position loop has a damping ratio of "
                        f"{zeta:.3g}, below {MIN_DAMPING_RATIO:g}: its resonance is narrower "
                        "than the frequency-domain analysis resolves")


def check_registers(scenario: Scenario) -> None:
    """Refuse (ScenarioError) channel delays whose packet registers make the sampled model's
    exact closed loop larger than MAX_REGISTER_STATES (`design` and `identify` use its poles)."""
    from telepass.analysis.sampled_poles import register_states
    from telepass.analysis.twoport import Chain

    chain = Chain.from_scenario(scenario, "sampled")
    n = register_states(chain)
    if n <= MAX_REGISTER_STATES:
        return
    D_f, D_b = chain.delay_samples
    name = "forward" if D_f >= D_b else "backward"
    key = "channel.delay" if getattr(scenario.channel, name).delay is None else \
        f"channel.{name}.delay"
    raise ScenarioError(f"scenario '{scenario.name}'", key, f"delays of {D_f} (forward) and "
                        f"{D_b} (backward) samples put {n} packet registers in the sampled "
                        f"model's exact poles, beyond the {MAX_REGISTER_STATES} it computes with "
                        "(design: use --model continuous)")


def _check_operator_force(scenario: Scenario, source: str) -> None:
    """A slave command on F_h over a delayed channel: the open two-port's poles (v_m imposed)
    then need the master's delayed held command, which the models do not carry."""
    from telepass.analysis.twoport import channel_delays
    from telepass.controllers import registry
    from telepass.controllers.gains import gain_matrix, state_space

    c = scenario.controller
    if channel_delays(scenario) == (0.0, 0.0):
        return
    if state_space(c) is not None:
        raise ScenarioError(source, "channel.delay", "the frequency-domain models of a "
                            f"{c.type} controller are undelayed (each site's copy of its state "
                            "sees different inputs over a delay); analyse without the delay")
    if gain_matrix(c)[1, 4] == 0.0:
        return
    raise ScenarioError(source, registry.of(c).operator_force_key, "the slave's command uses "
                        "the operator force F_h over a delayed channel, which the "
                        "frequency-domain poles do not model (set it to 0, or analyse without "
                        "the delay)")
