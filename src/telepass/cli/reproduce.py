"""`telepass reproduce`: the paper's Section VI figures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from telepass.cli.common import (
    FormatOption,
    command_line,
    fail,
    figure_formats,
    new_console,
    write_failed,
)
from telepass.errors import ScenarioError


def reproduce(
    ctx: typer.Context,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("telepass-out/reproduce"),
    fmt: FormatOption = None,
) -> None:
    """Reproduce Section VI (Figs. 3-7): figures, metrics.json and summary.md."""
    from telepass.studies.reproduce import reproduce as run_reproduce

    try:
        claims = run_reproduce(out, figure_formats(fmt), command_line(ctx))
    except ScenarioError as exc:
        raise fail(str(exc), 2) from None
    except OSError as exc:
        raise write_failed(out, exc) from None
    table = Table(title="telepass reproduce: Section VI")
    for column in ("figure", "the paper says", "measured", "holds"):
        table.add_column(column)
    for c in claims:
        table.add_row(Text(c.figure), Text(c.statement), Text(c.value),
                      "yes" if c.holds else "NO")
    console = new_console()
    console.print(table)
    console.print(f"{sum(c.holds for c in claims)} of {len(claims)} statements hold; "
                  f"written to {out}/", highlight=False, markup=False)
