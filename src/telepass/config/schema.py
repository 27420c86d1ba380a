"""Scenario schema: one validated description of devices, controller, human, wall and TDPC.

Unknown keys, wrong types, NaN/inf and out-of-range values are rejected by pydantic; the loader
(`telepass.config.loading`) turns those rejections into one-line `ScenarioError`s.
"""

from __future__ import annotations

import math
import unicodedata
from typing import Annotated, Literal, get_args

from pydantic import (
    AfterValidator,
    BeforeValidator,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    model_serializer,
    model_validator,
)
from pydantic_core import PydanticCustomError

from telepass.config import devices, setpoint_types
from telepass.config.environment import Normal, Segment, Wall, check_dof, check_segments
from telepass.config.environment import with_default_normal as _with_default_normal
from telepass.config.setpoint_types import (
    CircleSetpoint,
    LineSetpoint,
    LissajousSetpoint,
    TableSetpoint,
)
from telepass.config.strict import Strict as _Strict
from telepass.controllers import per_axis as controller_axes
from telepass.controllers import registry

# the four-channel blocks and the gain sizes, also importable from here (their first home)
from telepass.controllers.four_channel import PD, FourChannelBlocks  # noqa: F401
from telepass.controllers.kind import GAIN_ROW, MAX_ORDER  # noqa: F401


def _invertible(value: float) -> float:
    """A number the build divides by: refused when its reciprocal overflows to inf."""
    if value > 0 and math.isinf(1.0 / value):
        raise ValueError("is too small to compute with (its reciprocal overflows to inf)")
    return value


def _squarable(value: float) -> float:
    """A number the build squares: refused when its square overflows to inf."""
    if math.isinf(value * value):
        raise ValueError("is too large to compute with (its square overflows to inf)")
    return value


def _one_line(value: str) -> str:
    """A name: no control character (NUL, newline, ...), so it stays one line and a file name."""
    if any(unicodedata.category(c) == "Cc" for c in value):
        raise ValueError("must not hold control characters such as NUL or a newline")
    return value


def _angular(value: float) -> float:
    """A frequency the build turns into a rate, 2 pi f: refused when that overflows to inf."""
    if math.isinf(2.0 * math.pi * value):
        raise ValueError("is too large to compute with (2 pi times it overflows to inf)")
    return value


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
# Masses and the sample rate: the build uses their reciprocals (1/M, T = 1/rate) and squares.
Representable = Annotated[float, Field(gt=0), AfterValidator(_invertible),
                          AfterValidator(_squarable)]

Preset = Literal["none", "standard", "extended-full", "extended", "extended-conservative",
                 "delayed", "delayed-extended", "two-layer"]
PRESET_NAMES: tuple[str, ...] = get_args(Preset)  # `telepass.config.presets.PRESETS` defines each
Dissipation = Literal["always", "when-negative", "never"]


Resolution = Annotated[float, Field(ge=0), AfterValidator(_invertible)]  # m, 0: exact


def _per_axis(item):
    """`item` or a list of them (one per axis); a refusal names the form that was given."""
    return Annotated[Annotated[item, Tag("number")] | Annotated[list[item], Tag("list")],
                     Discriminator(lambda v: "list" if isinstance(v, list) else "number")]


class Device(_Strict):
    """A rigid body with viscous friction on each axis, eq. (1); a number where a list of
    `dof` numbers is allowed means the same on every axis (`telepass.config.devices`)."""

    model: devices.ModelName | None = None  # a built-in device model: what `mass` etc. omit
    mass: _per_axis(Representable) | None = None  # kg, per axis (or `inertia`)
    inertia: list[list[float]] | None = None  # kg, dof x dof, symmetric positive definite
    damping: _per_axis(NonNegative)  # Ns/m, per axis
    initial_position: _per_axis(float) = 0.0  # m
    max_force: _per_axis(Positive) | None = None  # N per axis: the actuator saturates
    max_force_norm: Positive | None = None  # N, on |F| (1-DOF: the same as max_force)
    workspace_radius: Positive | None = None  # m, around the origin: reported when left
    workspace_box: list[Positive] | None = None  # m per axis, |q_i| <= box_i
    position_resolution: _per_axis(Resolution) | None = None  # m; None: sensors'
    _filled: frozenset[str] = PrivateAttr(default=frozenset())  # keys taken from `model`

    @model_validator(mode="after")
    def _completed(self) -> Device:
        return devices.complete(self)

    @model_serializer(mode="wrap")
    def _as_given(self, handler):
        """A dump holds what the scenario gave: a model's values are None there, so that a
        changed `model` (`--set master.model=falcon`) brings its own."""
        data = handler(self)
        return {**data, **dict.fromkeys(self._filled & data.keys())}


# A controller's `type` is one of `telepass.controllers.registry.names()`, checked when the
# scenario is validated (a type registered after import counts), with pydantic's own words.
def _known_type(value: object) -> object:
    names = registry.names()
    if value not in names:
        expected = ", ".join(repr(name) for name in names[:-1]) + f" or {names[-1]!r}"
        raise PydanticCustomError("literal_error", "Input should be {expected}",
                                  {"expected": expected})
    return value


ControllerType = Annotated[str, BeforeValidator(_known_type)]
Matrix = list[list[float]]


def _scale_form(item):
    """`item`, a list of them (per axis) or a matrix; a refusal names the form given."""
    return Annotated[Annotated[item, Tag("number")] | Annotated[list[item], Tag("list")]
                     | Annotated[Matrix, Tag("matrix")],
                     Discriminator(lambda v: "number" if not isinstance(v, list) else
                                   "matrix" if v and isinstance(v[0], list) else "list")]


class Controller(_Strict):
    """A bilateral controller: `type` selects its module (`telepass.controllers.registry`),
    which builds its gains and checks the keys of its own; the others are refused.

    `kp`, `kv`, `position_scale`, `force_scale` are the built-in controllers' parameters; the
    scales are also the chain's ideal (eq. 13) and the energy scaling (eq. 15) of every type.
    With dof > 1 each may be per axis, the position scale a matrix
    (`telepass.controllers.per_axis` checks the forms, `telepass.controllers.gains_nd` uses them).
    """

    type: ControllerType = registry.DEFAULT
    # dof > 1: a number, or one per axis; position_scale also a dof x dof matrix (a frame
    # map, `telepass.controllers.gains_nd`); checked against `dof` by `Scenario`
    kp: _per_axis(NonNegative)  # N/m
    kv: _per_axis(NonNegative)  # Ns/m
    position_scale: _scale_form(Annotated[float, Field(gt=0), AfterValidator(_invertible)])  # mu
    force_scale: _per_axis(Positive)  # lam
    # the keys of one type each (`telepass.controllers.registry.owner`)
    gains: Matrix | None = None  # `controllers.gain_matrix`: rows (F_m, F_s), columns GAIN_ROW
    blocks: FourChannelBlocks | None = None  # `controllers.four_channel`: blocks one by one
    # `controllers.state_space`, discrete at the sample rate, on y = GAIN_ROW:
    # x(k+1) = A x(k) + B y(k), (F_m, F_s) = C x(k) + D y(k); 1 <= len(A) <= MAX_ORDER
    A: Matrix | None = None
    B: Matrix | None = None
    C: Matrix | None = None
    D: Matrix | None = None

    @model_validator(mode="after")
    def _keys_of_its_type(self) -> Controller:
        kind = registry.of(self)
        for key in type(self).model_fields:
            owner = registry.owner(key)
            if owner is not None and owner is not kind and getattr(self, key) is not None:
                raise ValueError(f"{key}: only for type {owner.name!r} (this is {self.type!r})")
        kind.validate(self)
        return self


class SineSetpoint(_Strict):
    type: Literal["sine"]
    amplitude: float  # m
    frequency: Annotated[float, Field(ge=0), AfterValidator(_angular)]  # Hz
    phase: float = 0.0  # rad
    offset: float = 0.0  # m
    direction: list[float] | None = None  # the sine's axis, a unit vector; None: [1, 0, 0]


class ConstantSetpoint(_Strict):
    type: Literal["constant"]
    position: float = 0.0  # m
    direction: list[float] | None = None  # `position` is along it; None: [1, 0, 0]


Setpoint = Annotated[SineSetpoint | ConstantSetpoint | LineSetpoint | CircleSetpoint
                     | LissajousSetpoint | TableSetpoint, Field(discriminator="type")]


class Human(_Strict):
    """A spring-damper between a set-point trajectory and the master handle (in n-D: the same
    stiffness and damping on every axis)."""

    stiffness: NonNegative  # N/m
    damping: NonNegative  # Ns/m
    setpoint: Setpoint


class Environment(_Strict):
    """The paper's unilateral spring wall, the plane n . q_s = wall_position (in contact while
    n . q_s < wall_position: q_s < wall_position in 1-DOF), and further walls
    (`telepass.config.environment`)."""

    wall_position: float  # m
    damping: NonNegative = 0.0  # Ns/m, only while in contact
    segments: list[Segment] = Field(min_length=1)
    wall_normal: Normal = [1.0]  # unit, out of the wall; the x axis of `dof` when absent
    walls: list[Wall] = []

    @model_validator(mode="after")
    def _segments_ordered(self) -> Environment:
        check_segments(self.segments)
        return self

    @property
    def has_wall(self) -> bool:
        """Whether anything is there to touch: a segment with stiffness, or wall damping. Without
        one the slave moves through `wall_position` freely and no sample is in contact."""
        return self.damping > 0.0 or any(seg.stiffness > 0.0 for seg in self.segments)


class Tdpc(_Strict):
    """Time Domain Passivity Control: a preset, optionally refined option by option."""

    preset: Preset = "extended"
    alpha: NonNegative = 1000.0  # eq. (16) gain, Ns/(m J)
    # Ns/m. Omitted: per port, the sampled-data default M * sample_rate (half the limit
    # 2 M * sample_rate beyond which a held damper destabilises the device, see
    # `telepass.config.presets.sampled_damping_limit`); "none": unlimited, as in the paper.
    max_damping: Positive | Literal["none"] | None = None
    damper_location: Literal["master", "both"] = "master"  # "both": one at each port
    # dof > 1: one observer on the port power F . v ("total") or one per axis ("per-axis";
    # `telepass.sim.nd`); 1-DOF runs are the same under both
    energy: Literal["total", "per-axis"] = "total"
    device_dynamics: bool | None = None  # None: from the preset
    master_dissipation: Dissipation | None = None
    slave_dissipation: Dissipation | None = None
    energy_scaling: bool | None = None
    # 1/s, per-port presets: the slave's passivated reference is pulled back towards the
    # received master position at this rate, inside the passivated flow (0: off; None: the
    # preset's, `telepass.config.presets.DRIFT_GAIN`)
    drift_gain: NonNegative | None = None
    # preset "two-layer" (`telepass.sim.tanks`): each site's energy tank, J. It starts at
    # tank_desired (H_d); the actuator may spend only what lies above tank_floor; the master's
    # tank-level controller draws from the operator below H_d; above tank_max (H_max) the
    # excess is dissipated. Omitted: H_d from the scenario (`tank_desired_default`), H_max 5 H_d
    tank_floor: NonNegative = 0.01
    tank_desired: Positive | None = None
    tank_max: Positive | None = None
    # share of its tank a site sends per sample (the master: above tank_floor, the slave: above
    # H_d), 1/sample
    transfer_share: Annotated[float, Field(ge=0, le=1)] = 0.002
    # Ns/m, the tank-level controller's largest damping (omitted: `presets.tank_damping`)
    tank_damping: NonNegative | None = None

    # the H_d the scenario's tanks use where tank_desired is omitted (`Scenario._tanks`)
    _derived_desired: float = PrivateAttr(default=1.0)

    @property
    def tank_levels(self) -> tuple[float, float]:
        """(H_d, H_max), J: as given, else H_d from the scenario (`tank_desired_default`) and
        H_max = 5 H_d."""
        H_d = self.tank_desired if self.tank_desired is not None else self._derived_desired
        return H_d, self.tank_max if self.tank_max is not None else 5.0 * H_d


# two-layer: the slave's tank holds TANK_BASE (J, the level chosen from a scan at 50 ms, 500 ms
# and 1 s on the paper's chain) plus its friction over the round trip
# (`tank_desired_default`)
TANK_BASE = 1.0


def tank_desired_default(scenario: Scenario) -> float:
    """The two-layer tanks' default H_d, J, from the scenario.

    H_d = TANK_BASE + P_s t_rt: the slave's tank must pay its device's friction for the round
    trip t_rt (both directions' delay + jitter) before the energy it asks for can arrive. P_s
    is that friction's mean power on the set-point's stroke, 1/2 b_s (mu A omega)^2 (a sine of
    amplitude A and angular frequency omega moves the slave at mu A omega cos(omega t); the mean
    of b v^2 over a period is half its peak), 0 for a constant set-point.
    """
    rt = round_trip(scenario)
    if rt == 0.0:  # nothing to wait for (and no inf * 0 for an overflowing set-point)
        return TANK_BASE
    speed = setpoint_speed(scenario)
    b_s = scenario.slave.damping
    if scenario.dof == 1:
        speed *= scenario.controller.position_scale
    else:  # b_s along the sine's direction u: u^T B_s u (default u = x), mu along u
        from telepass.controllers.per_axis import scales_along

        u = getattr(scenario.human.setpoint, "direction", None) or [1.0]
        speed *= scales_along(scenario.controller, scenario.dof,
                              (list(u) + [0.0] * scenario.dof)[:scenario.dof])[0]
        per_axis = b_s if isinstance(b_s, list) else [b_s] * scenario.dof
        b_s = sum(ui * ui * bi for ui, bi in zip(u, per_axis, strict=False))
    return TANK_BASE + 0.5 * float(b_s) * speed * speed * rt


def setpoint_speed(scenario: Scenario) -> float:
    """The set-point's peak speed, m/s: A omega for a sine (omega = 2 pi f), 0 if constant."""
    sp = scenario.human.setpoint
    return abs(sp.amplitude) * 2.0 * math.pi * sp.frequency if sp.type == "sine" else 0.0


def round_trip(scenario: Scenario) -> float:
    """Both directions' delay + jitter, s: how long a request takes to be answered."""
    return sum(d.delay + d.jitter for d in (scenario.channel.direction("forward"),
                                           scenario.channel.direction("backward")))


class Sensors(_Strict):
    """What the controller measures; all ideal by default. Noise is drawn from `seed`."""

    velocity: Literal["backward-difference", "measured"] = "backward-difference"
    # m, encoder step (positions quantised, q / step); 0: exact
    position_resolution: Annotated[float, Field(ge=0), AfterValidator(_invertible)] = 0.0
    force_noise: NonNegative = 0.0  # N, std of Gaussian noise on each force sensor (F_h, F_e)
    force_bias: float = 0.0  # N, added to each force sensor


class Actuators(_Strict):
    max_force: Positive | None = None  # N, saturation of each actuator; None: unlimited


class Integrator(_Strict):
    """Plant integration between samples: classical RK4 with at least `substeps` steps."""

    substeps: int = Field(default=2, ge=1, le=10_000)


class Contact(_Strict):
    """How presses, rebounds and contact verdicts are found (`telepass.metrics.contact`)."""

    press_gap: Positive | None = None  # s; None: 4 periods of the slave's position loop
    rebound_fraction: Annotated[float, Field(ge=0, lt=1)] = 0.05  # of the press's peak
    rebound_floor: NonNegative = 1e-6  # m
    decay_ratio: Annotated[float, Field(gt=0)] = 0.9  # successive heights at least this: bouncing


Fraction = Annotated[float, Field(ge=0, lt=1)]
# Channel times are bounded so that their sample arithmetic stays far inside int64: each of
# delay and jitter at most MAX_DELAY seconds and MAX_DELAY_SAMPLES samples at the sample rate
# (`Scenario._bounded_delays`); a drawn total delay is clipped in `telepass.delays.to_samples`.
MAX_DELAY = 3600.0  # s
MAX_DELAY_SAMPLES = 2**32
Delay = Annotated[float, Field(ge=0, le=MAX_DELAY)]


class ChannelDirection(_Strict):
    """The channel in one direction; see `telepass.sim.channel` for the exact definitions."""

    delay: Delay = 0.0  # s, one way, constant part; at most MAX_DELAY
    jitter: Delay = 0.0  # s: half-width (uniform), std (normal), mean (pareto); <= MAX_DELAY
    jitter_distribution: Literal["uniform", "normal", "pareto"] = "uniform"
    loss: Fraction = 0.0  # long-run fraction of packets lost
    loss_model: Literal["bernoulli", "gilbert-elliott"] = "bernoulli"
    burst: Annotated[float, Field(ge=1)] = 3.0  # packets, mean loss burst (gilbert-elliott)
    order: Literal["fifo", "newest"] = "fifo"


class ChannelOverride(_Strict):
    """Keys of one direction that differ from the [channel] table (unset: as there)."""

    delay: Delay | None = None
    jitter: Delay | None = None
    jitter_distribution: Literal["uniform", "normal", "pareto"] | None = None
    loss: Fraction | None = None
    loss_model: Literal["bernoulli", "gilbert-elliott"] | None = None
    burst: Annotated[float, Field(ge=1)] | None = None
    order: Literal["fifo", "newest"] | None = None


class Channel(ChannelDirection):
    """Master -> slave (`forward`) and slave -> master (`backward`); all zero: ideal."""

    forward: ChannelOverride = ChannelOverride()
    backward: ChannelOverride = ChannelOverride()

    @model_validator(mode="after")
    def _feasible_bursts(self) -> Channel:
        # Gilbert-Elliott with mean bursts of B packets leaves at least one good packet
        # between bursts on average: its loss stays below B / (1 + B).
        for name in ("forward", "backward"):
            d = self.direction(name)
            if d.loss_model == "gilbert-elliott" and d.loss >= d.burst / (1.0 + d.burst):
                key = "loss" if getattr(self, name).loss is None else f"{name}.loss"
                raise ValueError(f"{key}: {d.loss} is not reachable with gilbert-elliott bursts "
                                 f"of {d.burst:g} packets (below {d.burst / (1 + d.burst):.3g})")
        return self

    def direction(self, name: str) -> ChannelDirection:
        """The resolved parameters of `forward` or `backward`."""
        override = getattr(self, name).model_dump(exclude_none=True)
        base = {key: getattr(self, key) for key in ChannelDirection.model_fields}
        return ChannelDirection(**{**base, **override})

    @property
    def ideal(self) -> bool:
        """No delay, jitter or loss either way: each site sees the other's same sample."""
        return all(d.delay == d.jitter == d.loss == 0.0
                   for d in (self.direction("forward"), self.direction("backward")))


MAX_SAMPLES = 100_000_000


class Scenario(_Strict):
    name: Annotated[str, Field(min_length=1), AfterValidator(_one_line)]
    description: str = ""
    dof: Literal[1, 2, 3] = 1  # translational axes; the time-domain kernel runs 1 (`config.dof`)
    duration: Positive  # s
    sample_rate: Representable = 1000.0  # Hz
    master: Device
    slave: Device
    controller: Controller
    human: Human
    environment: Environment
    tdpc: Tdpc = Tdpc()
    sensors: Sensors = Sensors()
    actuators: Actuators = Actuators()
    integrator: Integrator = Integrator()
    contact: Contact = Contact()
    channel: Channel = Channel()
    seed: int = Field(default=0, ge=0, lt=2**63)  # of the sensor noise: same seed, same run

    @model_validator(mode="before")
    @classmethod
    def _wall_normal_of_dof(cls, data):
        return _with_default_normal(data)

    @model_validator(mode="after")
    def _walls_of_dof(self) -> Scenario:
        check_dof(self.environment, getattr(self, "dof", 1))
        return self

    @model_validator(mode="after")
    def _axes(self) -> Scenario:
        for site in devices.SITES:
            devices.check_axes(getattr(self, site), self.dof, site)
        setpoint_types.check_axes(self.human.setpoint, self.dof)
        controller_axes.check_axes(self.controller, self.dof)
        return self

    @model_validator(mode="after")
    def _tanks(self) -> Scenario:
        # this scenario's own copy: a Tdpc instance (the default one) may be shared
        tdpc = self.tdpc.model_copy()
        tdpc._derived_desired = tank_desired_default(self)
        object.__setattr__(self, "tdpc", tdpc)  # frozen: set before anyone reads it
        H_d, H_max = self.tdpc.tank_levels
        if not self.tdpc.tank_floor < H_d <= H_max:
            raise ValueError(f"tdpc.tank_desired: the tank levels must satisfy tank_floor "
                             f"({self.tdpc.tank_floor}) < tank_desired ({H_d:g}) <= "
                             f"tank_max ({H_max:g}) J")
        return self

    @model_validator(mode="after")
    def _bounded_length(self) -> Scenario:
        if self.duration * self.sample_rate > MAX_SAMPLES:
            raise ValueError(f"duration: more than {MAX_SAMPLES} samples at this sample_rate")
        if self.duration * self.sample_rate < 1:
            raise ValueError("duration: shorter than one sample period")
        return self

    @model_validator(mode="after")
    def _bounded_delays(self) -> Scenario:
        for name in ("forward", "backward"):
            d = self.channel.direction(name)
            for key in ("delay", "jitter"):
                samples = getattr(d, key) * self.sample_rate
                if samples > MAX_DELAY_SAMPLES:
                    own = getattr(getattr(self.channel, name), key) is not None
                    raise ValueError(f"channel.{name + '.' if own else ''}{key}: "
                                     f"{getattr(d, key):g} s is {samples:.4g} samples at "
                                     f"sample_rate {self.sample_rate:g}, more than "
                                     f"{MAX_DELAY_SAMPLES} (2^32)")
        return self

    @property
    def n_samples(self) -> int:
        """Number of sample periods; samples are k = 0 .. n_samples."""
        return int(round(self.duration * self.sample_rate))
