"""TDPC presets and options (no compiled code): what each preset switches on, resolved per run.

Presets are names for combinations of the fine-grained options; there is one code path
(`telepass.sim.tdpc`, eq. 7-16).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from telepass.config.schema import Scenario, Tdpc, round_trip, setpoint_speed
from telepass.controllers import per_axis
from telepass.errors import ScenarioError

NEVER, ALWAYS, WHEN_NEGATIVE = 0, 1, 2
# 1/s, the per-port presets' drift gain (Fjakob's K_drift, research note A.2): without it a
# slave that fell behind the delayed master never comes back, and beyond 0.5 s one way it no
# longer reaches the wall (README, "Passivity over a delayed channel")
DRIFT_GAIN = 5.0
_DISSIPATION_CODES = {"never": NEVER, "always": ALWAYS, "when-negative": WHEN_NEGATIVE}

# Each preset fixes the fine-grained options (their names: `telepass.config.schema.Preset`).
# `drift_gain` (1/s, a [tdpc] key that overrides it) acts only in the per-port presets.
# `balance`: "single", the paper's one balance of both actuators (eq. 8-15, `balance_update`);
# "per-port", the two-port approach for a delayed channel (an observer and a passivity
# controller at each site, `telepass.sim.ports`).
PRESETS: dict[str, dict[str, object]] = {
    "none": {"enabled": False, "balance": "single", "device_dynamics": False,
             "master_dissipation": "never", "slave_dissipation": "never",
             "energy_scaling": False},
    "standard": {"enabled": True, "balance": "single", "device_dynamics": False,
                 "master_dissipation": "never", "slave_dissipation": "never",
                 "energy_scaling": False},
    "extended-full": {"enabled": True, "balance": "single", "device_dynamics": True,
                      "master_dissipation": "always", "slave_dissipation": "always",
                      "energy_scaling": True},
    "extended": {"enabled": True, "balance": "single", "device_dynamics": True,
                 "master_dissipation": "when-negative", "slave_dissipation": "always",
                 "energy_scaling": True},
    "extended-conservative": {"enabled": True, "balance": "single", "device_dynamics": True,
                              "master_dissipation": "when-negative",
                              "slave_dissipation": "when-negative", "energy_scaling": True},
    "delayed": {"enabled": True, "balance": "per-port", "device_dynamics": False,
                "master_dissipation": "never", "slave_dissipation": "never",
                "energy_scaling": False, "drift_gain": DRIFT_GAIN},
    "delayed-extended": {"enabled": True, "balance": "per-port", "device_dynamics": False,
                         "master_dissipation": "when-negative", "slave_dissipation": "always",
                         "energy_scaling": True, "drift_gain": DRIFT_GAIN},
    # the two-layer approach (Franken et al., T-RO 2011): the controller as transparency layer,
    # an energy tank per site as passivity layer (`telepass.sim.tanks`)
    "two-layer": {"enabled": True, "balance": "two-layer", "device_dynamics": False,
                  "master_dissipation": "never", "slave_dissipation": "never",
                  "energy_scaling": False},
}
# The [tdpc] keys that refine a preset, in the order a label names them.
REFINEMENTS = ("device_dynamics", "master_dissipation", "slave_dissipation", "energy_scaling")
# The two-layer preset's tank keys, named by a label when not at their defaults.
TANK_KEYS = ("tank_floor", "tank_desired", "tank_max", "transfer_share", "tank_damping")


@dataclass(frozen=True)
class TdpcOptions:
    """The resolved options of one run."""

    preset: str
    enabled: bool
    balance: str
    device_dynamics: bool
    master_dissipation: str
    slave_dissipation: str
    energy_scaling: bool
    alpha: float
    max_damping: float | str | None
    damper_location: str
    drift_gain: float = 0.0
    energy: str = "total"  # dof > 1: "total" or "per-axis" (`telepass.sim.nd`)
    # two-layer: J, J, J, 1/sample, Ns/m, resolved (`telepass.config.schema.Tdpc.tank_levels`)
    tank_floor: float = Tdpc.model_fields["tank_floor"].default
    tank_desired: float = 1.0
    tank_max: float = 5.0
    transfer_share: float = Tdpc.model_fields["transfer_share"].default
    tank_damping: float | None = None  # None: from the scenario (`tank_damping`)
    tanks_given: tuple[str, ...] = ()  # the TANK_KEYS the [tdpc] section sets off their default

    @property
    def per_port(self) -> bool:
        return self.enabled and self.balance == "per-port"

    @property
    def two_layer(self) -> bool:
        return self.enabled and self.balance == "two-layer"

    def as_dict(self) -> dict[str, object]:
        """The options a run's metrics.json lists (what `tanks_given` says, the label names)."""
        options = asdict(self)
        del options["tanks_given"]
        return options

    @property
    def label(self) -> str:
        """What ran, as a name: the preset's, or `<preset>+<key>=<value>` per refined key.

        A key counts when it differs from the preset's own value (REFINEMENTS order), e.g.
        `standard+device_dynamics=true`, then a per-port preset's drift gain if not its own
        (`DRIFT_GAIN`) and the two-layer preset's tank keys set in [tdpc] off their schema
        defaults (`two-layer+tank_desired=2`; a derived H_d is not named), then
        `energy=per-axis` under per-axis energy; `none` has no balance to refine and stays
        `none`.
        """
        own = PRESETS[self.preset]
        if not own["enabled"]:
            return self.preset
        changed = [f"{key}={_text(getattr(self, key))}" for key in REFINEMENTS
                   if getattr(self, key) != own[key]]
        if self.per_port and self.drift_gain != own.get("drift_gain", 0.0):
            changed.append(f"drift_gain={self.drift_gain:g}")
        if self.two_layer:
            changed += [f"{key}={getattr(self, key):g}" for key in self.tanks_given]
        if self.energy == "per-axis":  # dof > 1: one observer per axis (`telepass.sim.nd`)
            changed.append("energy=per-axis")
        return "+".join([self.preset, *changed])


def _text(value: object) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def resolve(section: Tdpc, preset: str | None = None) -> TdpcOptions:
    """Options from a scenario's [tdpc] section; `preset` replaces the section's preset.

    Explicit fine-grained keys in the section refine the preset (except under `none`).
    """
    name = preset or section.preset
    if name not in PRESETS:
        raise ScenarioError("--tdpc", None, f"unknown preset {name!r} (presets: "
                            f"{', '.join(PRESETS)})")
    options = {"drift_gain": 0.0, **PRESETS[name]}
    if section.drift_gain is not None:
        options["drift_gain"] = section.drift_gain
    if options["enabled"]:
        for key in REFINEMENTS:
            value = getattr(section, key)
            if value is not None:
                options[key] = value
    if options["balance"] == "two-layer":
        refined = [key for key in REFINEMENTS if options[key] != PRESETS[name][key]]
        if refined:
            raise ScenarioError("[tdpc]", refined[0], f"preset {name!r} keeps no balance to "
                                "refine: its tanks book each actuator's energy as it is")
    if options["balance"] == "per-port" and options["device_dynamics"]:
        raise ScenarioError("[tdpc]", "device_dynamics",
                            f"preset {name!r} balances each port on its own; crediting a "
                            "device's kinetic co-energy across a delay has no passive form "
                            "(README, Delayed channel)")
    H_d, H_max = section.tank_levels
    given = tuple(key for key in TANK_KEYS
                  if getattr(section, key) != Tdpc.model_fields[key].default)
    return TdpcOptions(preset=name, alpha=section.alpha, max_damping=section.max_damping,
                       damper_location=section.damper_location, energy=section.energy,
                       tank_floor=section.tank_floor, tank_desired=H_d, tank_max=H_max,
                       transfer_share=section.transfer_share, tanks_given=given,
                       tank_damping=section.tank_damping, **options)  # type: ignore[arg-type]


def sampled_damping_limit(M: float, sample_rate: float) -> float:
    """Largest damping a held, backward-difference damper can put on a mass M: 2 M / T.

    With d held over a period T from v^(k) = (q(k) - q(k-1)) / T, a free mass obeys
    v(k+1) = v(k) - a v^(k) and v^(k+1) = v(k) - (a/2) v^(k), a = d T / M, whose
    characteristic polynomial z^2 - (1 - a/2) z + a/2 has both roots inside the unit circle
    iff a < 2 (Jury: |a/2| < 1 and |1 - a/2| < 1 + a/2). Friction only adds damping.
    """
    return 2.0 * M * sample_rate


def default_max_damping(M: float, sample_rate: float) -> float:
    """The default `max_damping` of a port: half the sampled-data limit, M / T.

    At a = 1 the roots are 0.25 +- 0.66j (|z| = 0.71): well damped, with margin for friction,
    the controller's own gains and a slightly wrong mass.
    """
    return 0.5 * sampled_damping_limit(M, sample_rate)


def energy_scale(options: TdpcOptions, scenario: Scenario) -> float:
    """eq. (15): the weight lam/mu of the slave side with energy scaling, else 1."""
    return per_axis.energy_scale(scenario) if options.energy_scaling else 1.0  # dof > 1 too


def max_damping(options: TdpcOptions, scenario: Scenario) -> tuple[float, float]:
    """The damper limit of the master's and of the slave's port, Ns/m.

    A per-port preset's guarantee rests on its harvest damper being a passive, sampled one:
    an unlimited damper (`"none"`) or one above `sampled_damping_limit` of the master (2 M / T,
    where the held damper makes the free master ring with growing amplitude and the energy
    it books is no longer the energy it takes) is refused with a ScenarioError.
    """
    if options.per_port:
        limit = sampled_damping_limit(scenario.master.mass, scenario.sample_rate)
        if options.max_damping == "none" or (options.max_damping is not None
                                             and float(options.max_damping) > limit):
            raise ScenarioError("[tdpc]", "max_damping",
                                f"{options.max_damping!r} voids the guarantee of preset "
                                f"{options.preset!r}: its harvest damper must be at most 2 M / T"
                                f" = {limit:g} Ns/m (master {scenario.master.mass:g} kg at "
                                f"{scenario.sample_rate:g} Hz)")
    if options.max_damping == "none":
        return np.inf, np.inf
    if options.max_damping is not None:
        return float(options.max_damping), float(options.max_damping)
    return tuple(default_max_damping(d.mass, scenario.sample_rate)  # type: ignore[return-value]
                 for d in (scenario.master, scenario.slave))


def tank_damping(options: TdpcOptions, scenario: Scenario) -> float:
    """The two-layer tank-level controller's largest damping d_max, Ns/m.

    Omitted: H_d / (<v^2> t_rt), at most `default_max_damping` of the master (M / T, where the
    held damper leaves the free master well damped, `sampled_damping_limit`). Near H_d the TLC
    draws d v^2 = (d_max / H_d) v^2 (H_d - H), so the tank's deficit decays at the rate
    lambda = d_max <v^2> / H_d, with <v^2> = (A omega)^2 / 2 the master's mean square speed on
    the set-point's stroke. The deficit it sees comes back one round trip t_rt late (what the
    slave asks for); a first-order loop with a delay is stable for lambda t_rt < pi / 2, and the
    default takes lambda t_rt = TLC_LOOP_GAIN (1.3: 40 Ns/m on the paper's chain at 250 ms, the
    value of the README's scan; with 1.0 the slave drifted 19 mm at 1 s). On the ideal channel,
    or a constant set-point: M / T.
    A value given in [tdpc] is used as given, and refused above 2 M / T, where the held
    damper makes the free master ring with growing amplitude.
    """
    limit = sampled_damping_limit(scenario.master.mass, scenario.sample_rate)
    if options.tank_damping is not None:
        if options.tank_damping > limit:
            raise ScenarioError("[tdpc]", "tank_damping",
                                f"{options.tank_damping:g} Ns/m makes the held tank-level "
                                f"damper unstable: at most 2 M / T = {limit:g} Ns/m (master "
                                f"{scenario.master.mass:g} kg at {scenario.sample_rate:g} Hz)")
        return options.tank_damping
    cap = default_max_damping(scenario.master.mass, scenario.sample_rate)
    mean_square = 0.5 * setpoint_speed(scenario) ** 2
    slow = mean_square * round_trip(scenario)
    return min(cap, TLC_LOOP_GAIN * options.tank_desired / slow) if slow > 0.0 else cap


TLC_LOOP_GAIN = 1.3  # lambda t_rt of the default tank-level controller (`tank_damping`)


def dissipation_code(strategy: str) -> int:
    """NEVER, ALWAYS or WHEN_NEGATIVE for a `*_dissipation` option."""
    return _DISSIPATION_CODES[strategy]


def plant_credits(options: TdpcOptions) -> tuple[int, int]:
    """How `telepass.metrics.energy.net_generated_energy` credits the master's and the slave's
    friction for a run under `options`: as the preset's balance does, except that a per-port
    preset's `when-negative` counts as `always`.

    A per-port site credits its device's friction when its *own* margin would be negative
    (`telepass.sim.ports.observe`), a condition the plant alone cannot rebuild (it needs what
    the channel delivered); the plant's rule "when the sum over both devices would be positive"
    credits less (a port may be short while the other holds a surplus), so it reported 0.9-37 mJ
    generated where the observers had booked every joule. What a site credits is at most its
    device's real friction (by Cauchy-Schwarz B dq^2 / T <= the integral of B v^2 over the
    period), so with all of it credited, margins >= -unpaid imply net_generated_energy <=
    unpaid_m + s unpaid_s: the check stays independent of the observers.
    """
    if not options.enabled:
        return NEVER, NEVER
    codes = [dissipation_code(d) for d in (options.master_dissipation,
                                           options.slave_dissipation)]
    if options.per_port:
        codes = [ALWAYS if c == WHEN_NEGATIVE else c for c in codes]
    return codes[0], codes[1]


