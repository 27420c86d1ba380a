"""What every output says about itself, built in this one place for every writer.

Each JSON output (`metrics.json` of run and reproduce, `complementarity.json`, the
`design --json` answer, the sweep manifest `sweep.json`) starts with the same fields, and the
attributes of `sweep.nc` hold them too:

- `telepass_version`;
- `command`: the argument list as given, `["telepass", *sys.argv[1:]]` from the command
  line, null from the Python API;
- `overrides`: the `--set` strings given (a list), or what the API call was given: the
  overrides `load_scenario` applied to make the scenario (`given_overrides`), so a run of a
  scenario loaded with overrides records them;
- `seed`: the scenario's seed (of the sensor noise);
- `scenario`: the resolved, validated scenario document (a dict; its `name` holds the name).

Each run adds `tdpc_options`, its resolved TDPC options with their label. Nothing here reads
the clock, so the same command writes the same bytes again.

Figures say the same in fewer words: `caption` names the scenario, its controller type and
gains, mu and lam, the TDPC preset and the channel, under each figure's title; `figure_metadata`
is what their files carry (telepass's version, the command that made them, their title).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from telepass._version import __version__
from telepass.config.schema import Scenario
from telepass.io.jsontext import to_json

if TYPE_CHECKING:
    from telepass.config.presets import TdpcOptions

# A telepass.sim.result.Result; not imported, since Result imports this module.
Result = Any
Overrides = Sequence[str] | dict[str, Any] | None


def header(scenario: Scenario, overrides: Overrides = None,
           command: Sequence[str] | None = None) -> dict[str, Any]:
    """The provenance fields, in the order every output has them; `overrides`: those given,
    where the scenario does not record how it was made (`given_overrides`)."""
    from telepass.config.loading import given_overrides

    overrides = given_overrides(scenario) or overrides
    return {
        "telepass_version": __version__,
        "command": None if command is None else list(command),
        "overrides": dict(overrides) if isinstance(overrides, dict) else list(overrides or []),
        "seed": scenario.seed,
        "scenario": document(scenario),
    }


def document(scenario: Scenario) -> dict[str, Any]:
    """The resolved scenario as a JSON-ready dict; `Scenario.model_validate` reads it back."""
    return scenario.model_dump(mode="json")


def describe(payload: dict[str, Any], scenario: Scenario, overrides: Overrides = None,
             command: Sequence[str] | None = None) -> dict[str, Any]:
    """`payload` after the provenance fields; its own `scenario` (a name) gives way to the
    whole document."""
    body = {key: value for key, value in payload.items() if key != "scenario"}
    return {**header(scenario, overrides, command), **body}


def tdpc_options(options: TdpcOptions) -> dict[str, Any]:
    """The resolved options of one run, as a dict, with the label that names the run."""
    return {"label": options.label, **options.as_dict()}


def preset_options(scenario: Scenario, presets: Iterable[str]) -> dict[str, dict[str, Any]]:
    """`tdpc_options` of `scenario` run with each preset, by preset name."""
    from telepass.config.presets import resolve

    return {preset: tdpc_options(resolve(scenario.tdpc, preset)) for preset in presets}


def run_entry(result: Result) -> dict[str, Any]:
    """One run in a metrics.json: its metrics (the RUN dict), `device_limits` where a device
    states a limit (`telepass.metrics.device_limits`) and its `tdpc_options`."""
    from telepass.metrics.device_limits import device_limits

    limits = device_limits(result.scenario, result.series)
    return {**result.metrics, **({"device_limits": limits} if limits else {}),
            "tdpc_options": tdpc_options(result.tdpc)}


def runs(results: Iterable[Result]) -> dict[str, dict[str, Any]]:
    """Runs by label (see `TdpcOptions.label`), in the order given."""
    return {result.tdpc.label: run_entry(result) for result in results}


def netcdf_attrs(fields: dict[str, Any]) -> dict[str, str | int]:
    """NetCDF attributes hold text and numbers: text and integers as they are, the rest
    (the scenario document, lists, null) as strict JSON text."""
    return {key: value if isinstance(value, str | int) and not isinstance(value, bool)
            else to_json(value, compact=True) for key, value in fields.items()}


# The command line of the command running in this process (`commanding`), for the figures'
# metadata; None from the Python API.
_command: list[str] | None = None


@contextmanager
def commanding(command: Sequence[str]) -> Iterator[None]:
    """While a command runs: its argument list is the `command` of the figures it writes
    (processes it forks to draw them inherit it)."""
    global _command
    before, _command = _command, list(command)
    try:
        yield
    finally:
        _command = before


def figure_metadata(title: str | None) -> dict[str, str]:
    """What a figure file says about itself: telepass's version, the command line (or that
    the Python API made it) and the figure's title; keys as PNG, SVG and PDF name them
    (`telepass.plotting.style.save` keeps each format's own)."""
    import shlex

    made_by = ("telepass Python API" if _command is None
               else " ".join(shlex.quote(arg) for arg in _command))
    return {"Software": f"telepass {__version__}", "Creator": f"telepass {__version__}",
            "Description": made_by, "Subject": made_by, "Title": title or ""}


def caption(scenario: Scenario, preset: str | None = None) -> str:
    """One line naming what a figure shows: the scenario, its controller type and gains, mu
    and lam, the TDPC preset (a run's label; None: several, or none applies) and the
    channel."""
    c = scenario.controller
    scales = f"mu {_g(c.position_scale)}, lam {_g(c.force_scale)}"
    if not isinstance(c.position_scale, list) and not isinstance(c.force_scale, list):
        scales += f" (mu*lam {c.position_scale * c.force_scale:.4g})"
    parts = [f"scenario '{scenario.name}'", f"{c.type} {_gains(c)}", scales]
    if preset is not None:
        parts.append(f"TDPC {preset}")
    parts.append(_channel(scenario.channel))
    return "; ".join(parts)


def _g(value) -> str:
    """A number as `:g`, a per-axis list or a matrix (dof > 1) as `[a, b]` of them."""
    if isinstance(value, list):
        return "[" + ", ".join(_g(v) for v in value) + "]"
    return f"{value:g}"


def _gains(controller) -> str:
    """The gains a controller type is built from, as its `[controller]` keys give them."""
    gains = f"Kp {_g(controller.kp)} N/m, Kv {_g(controller.kv)} Ns/m"
    if controller.gains is not None:
        return "(its own gain matrix)"
    if controller.A is not None:
        return f"({len(controller.A)} states, its own A, B, C, D)"
    if controller.blocks is not None:
        given = [k for k, v in controller.blocks.model_dump().items() if v is not None]
        return f"({gains}; blocks {', '.join(given)} set)"
    return f"({gains})"


def _channel(channel) -> str:
    """`ideal channel`, or each direction's delay, jitter and loss."""
    if channel.ideal:
        return "ideal channel"

    def one(d) -> str:
        text = f"{d.delay * 1e3:g} ms"
        if d.jitter:
            text += f" +- {d.jitter * 1e3:g} ms {d.jitter_distribution} jitter"
        if d.loss:
            text += f", {d.loss * 100:.3g} % lost"
        return text

    forward, backward = (one(channel.direction(n)) for n in ("forward", "backward"))
    if forward == backward:
        return f"channel {forward} each way"
    return f"channel {forward} forward, {backward} backward"
