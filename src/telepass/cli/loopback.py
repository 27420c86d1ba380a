"""`telepass loopback`: the master and the slave as two processes over UDP on 127.0.0.1."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from telepass.cli.common import (
    FormatOption,
    command_line,
    fail,
    figure_formats,
    new_console,
    write_failed,
)

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a scenario field, e.g. channel.delay=0.02 (repeatable).")]
# the options `telepass site` shares
ScenarioArgument = Annotated[str, typer.Argument(help="Built-in scenario name or TOML file.")]
DurationOption = Annotated[float | None, typer.Option(
    help="Run length in s, at most the scenario's. Default: the scenario's.")]
TdpcOption = Annotated[str | None, typer.Option(help="TDPC preset. Default: the scenario's own.")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print timing.json.")]
RealtimeOption = Annotated[bool, typer.Option(
    "--realtime/--no-realtime",
    help="Ask for real-time scheduling (SCHED_FIFO, locked memory) when permitted.")]
WatchdogOption = Annotated[float | None, typer.Option(
    help="Seconds without a new packet before a site commands zero force. Default (on): the "
         "channel's delay + 4 jitter + 0.5 s; inf: off.")]
PeerTimeoutOption = Annotated[float, typer.Option(
    help="Seconds of silence from the other site before the run stops (a crashed peer).")]


def with_duration(scenario, duration: float | None):
    """The scenario shortened to `duration` s (longer: refused, `--set duration=` lengthens);
    stiffness segments that start later are left out, with a note."""
    from telepass.config.loading import load_scenario
    from telepass.errors import ScenarioError

    if duration is None:
        return scenario, []
    if not duration > 0:
        raise ScenarioError("--duration", None, f"must be positive (got {duration})")
    if duration > scenario.duration:
        raise ScenarioError("--duration", None, f"{duration:g} s is longer than the scenario's "
                            f"{scenario.duration:g} s: --duration shortens a run (lengthen it "
                            f"with --set duration={duration:g})")
    kept = [seg.model_dump() for seg in scenario.environment.segments if seg.start < duration]
    dropped = len(scenario.environment.segments) - len(kept)
    changes = {"duration": duration}
    if dropped:
        changes["environment.segments"] = kept or [scenario.environment.segments[0].model_dump()]
    notes = [f"{dropped} stiffness segment(s) start after --duration {duration:g} s: left out"
             ] if dropped else []
    return load_scenario(scenario, changes, "--duration"), notes


def loopback_command(
    ctx: typer.Context,
    scenario: ScenarioArgument = "paper",
    duration: DurationOption = None,
    tdpc: TdpcOption = None,
    out: Annotated[Path | None, typer.Option(
        help="Output directory. Default: telepass-out/loopback-<scenario name>.")] = None,
    as_json: JsonOption = False,
    realtime: RealtimeOption = True,
    watchdog: WatchdogOption = None,
    peer_timeout: PeerTimeoutOption = 1.0,
    set_: SetOption = None,
    fmt: FormatOption = None,
) -> None:
    """Rehearse the hardware loop: master and slave sites as two processes in wall-clock time,
    UDP on 127.0.0.1, the scenario's channel impairments injected at the sender; timing.json,
    timeseries.csv, figures, and the run replayed offline."""
    from telepass.config.dof import require_paper_wall_only, require_time_domain
    from telepass.config.loading import load_scenario
    from telepass.config.presets import resolve
    from telepass.errors import ScenarioError
    from telepass.io.jsontext import to_json
    from telepass.io.outdirs import default_out
    from telepass.io.outputs import OutputDir
    from telepass.io.provenance import describe
    from telepass.realtime.loopback import LoopbackError, Settings, report, run_loopback

    console = new_console()
    try:
        formats = figure_formats(fmt)
        if watchdog is not None and not watchdog > 0:
            raise ScenarioError("--watchdog", None, f"must be positive (got {watchdog})")
        if not peer_timeout > 0:
            raise ScenarioError("--peer-timeout", None, f"must be positive (got {peer_timeout})")
        sc = load_scenario(scenario, set_ or [])
        require_time_domain(sc, n_dof=True)  # dof > 1: the n-DOF sites and devices
        if sc.dof == 1:  # the n-DOF plant has every wall; here, not in a site process
            require_paper_wall_only(sc, "realtime")
        sc, notes = with_duration(sc, duration)
        resolve(sc.tdpc, tdpc)  # refuses an unknown preset
        if sc.dof == 1:
            from telepass.sim.simulate import run_substeps, site_inputs

            site_inputs(sc, resolve(sc.tdpc, tdpc))  # refuses what the sites cannot run
            run_substeps(sc)
        else:
            from telepass.sim.nd.build import site_inputs_nd

            site_inputs_nd(sc, resolve(sc.tdpc, tdpc))
        directory = out or default_out(f"loopback-{sc.name}")
        names = ["timing.json", "timeseries.csv",
                 *(f"figure-{kind}.{ext}" for kind in ("lateness", "run") for ext in formats)]
        target = OutputDir(directory, "loopback").claim(names)
    except ScenarioError as exc:
        raise fail(str(exc), 2) from None
    stderr = new_console()
    stderr.file = sys.stderr
    for note in notes:
        stderr.print(f"telepass loopback: {note}", markup=False, highlight=False)
    settings = Settings(tdpc=tdpc, realtime=realtime, watchdog=watchdog,
                        peer_timeout=peer_timeout)

    def running(addresses) -> None:
        stderr.print(f"telepass loopback: running {sc.duration:g} s (Ctrl-C stops both sites)",
                     markup=False, highlight=False)

    try:
        run = run_loopback(sc, settings, on_ready=running)
    except LoopbackError as exc:
        raise fail(str(exc), 1) from None
    except KeyboardInterrupt:
        raise fail("interrupted before the run started; both processes stopped", 130) from None
    timing, series = report(sc, settings, run)
    for role in ("master", "slave"):
        if not timing[role]["realtime_scheduling"]:
            stderr.print(f"telepass loopback: the {role} ran without real-time scheduling: "
                         f"{timing[role]['scheduling']}", markup=False, highlight=False)
    text = to_json(describe(timing, sc, set_, command_line(ctx)))
    try:
        target.write("timeseries.csv", lambda p: write_csv(p, series))
        target.write_text("timing.json", text)
        from telepass.io.provenance import caption
        from telepass.plotting.realtime import plot_lateness, plot_loopback_run

        shown = caption(sc, timing["tdpc"])
        for ext in formats:
            target.write(f"figure-lateness.{ext}",
                         lambda p: plot_lateness(timing, series, p, shown))
            target.write(f"figure-run.{ext}", lambda p: plot_loopback_run(timing, series, p, shown))
        target.finish()
    except (OSError, ScenarioError) as exc:
        raise write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
    else:
        m, s, p, r = timing["master"], timing["slave"], timing["packets"], timing["replay"]
        c = timing["channel"]

        def delay(role: str) -> str:
            value = timing[role]["one_way_delay_s"]["p50"]
            return "n/a" if value != value else f"{value * 1e6:.0f} us"

        channel = ("ideal" if c["ideal"] else
                   f"forward {c['forward']['delay_s'] * 1e3:g} ms, backward "
                   f"{c['backward']['delay_s'] * 1e3:g} ms")
        watchdog = ", ".join(f"{role} {timing[role]['watchdog_s']:g} s" for role in
                             ("master", "slave")) + " (on by default: --watchdog inf is off)"
        console.print(
            f"telepass loopback: {sc.name}, {timing['tdpc']}, {timing['samples']} samples"
            f"{' (interrupted)' if timing['interrupted'] else ''}\n"
            f"  lateness p50/p99/max [us]: master {m['p50_lateness_s'] * 1e6:.1f} / "
            f"{m['p99_lateness_s'] * 1e6:.1f} / {m['max_lateness_s'] * 1e6:.1f}, slave "
            f"{s['p50_lateness_s'] * 1e6:.1f} / {s['p99_lateness_s'] * 1e6:.1f} / "
            f"{s['max_lateness_s'] * 1e6:.1f}; real-time scheduling: "
            f"{'on' if timing['realtime_scheduling'] else 'off'}\n"
            f"  deadline misses: master {m['deadline_misses']}, slave {s['deadline_misses']}; "
            f"late exchanges: master {m['late_exchanges']}, slave {s['late_exchanges']}\n"
            f"  packets: sent {p['sent']}, lost {p['lost']}, dropped by the channel "
            f"{p['dropped_by_channel']}, reordered {p['reordered']}, rejected {p['rejected']}\n"
            f"  one-way delay, half the measured round trip, p50: at the master "
            f"{delay('master')}, at the slave {delay('slave')} (the channel injected: "
            f"{channel})\n"
            f"  watchdog: {watchdog}\n"
            f"  replay through the offline kernel: largest force difference "
            f"{r['max_abs_difference']:.3g} N; arrivals "
            + ("as the channel table predicts" if r["arrivals_as_predicted"] else
               "NOT as the channel table predicts (late exchanges or socket losses): the run "
               "is its replay, not `telepass run`") + "\n"
            f"written to {directory}/", markup=False, highlight=False)
    if timing["interrupted"]:
        raise typer.Exit(130)


def unit(name: str) -> str:
    """The unit of a real-time time series column (loopback's and site's)."""
    if name == "t" or name.startswith(("lateness", "busy")):
        return "s"
    if name.startswith("held"):
        return "sample"
    if name.startswith("q"):
        return "m"
    if name.startswith("v"):
        return "m/s"
    return "N"  # F_*, force_*


def write_csv(path: Path, series: dict) -> None:
    """The series as CSV, a header row `name [unit]`, each float exactly (17 digits)."""
    from telepass.io.columns import write_columns

    write_columns(path, series, {name: unit(name) for name in series})
