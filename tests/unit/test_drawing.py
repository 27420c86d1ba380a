"""Figure files drawn by `telepass.plotting.style.Drawing`: in its helper processes (Linux, more
than
one core) the same bytes as here, errors and warnings reach the command, nothing is left
running."""

import sys
import threading
import warnings
from functools import partial

import pytest

from telepass.plotting import style as figures
from telepass.plotting.style import Drawing


def _line(n: int, path) -> None:
    fig = figures.new_figure((4, 3))
    fig.subplots().semilogx(range(1, n + 2), [i * i for i in range(n + 1)], label="$x^2$")
    figures.title(fig, f"{n} points")
    figures.save(fig, path)


def _fails(path) -> None:
    raise ValueError("drawing failed")


def _warns(path) -> None:
    warnings.warn("something to say", UserWarning, stacklevel=1)
    path.write_bytes(b"x")


def _jobs() -> dict:
    return {f"line-{n}.{ext}": partial(_line, n) for n in (3, 30) for ext in ("png", "svg")}


def test_the_helpers_draw_the_same_bytes_as_this_process():
    here = {name: figures._draw((name, job))[0] for name, job in _jobs().items()}
    forks = (sys.platform.startswith("linux") and figures._cores() > 1
             and threading.active_count() == 1)
    with Drawing() as drawing:
        helped = drawing._process is not None
        calls = []
        drawn = drawing.render(_jobs(), meanwhile=lambda: calls.append(1))
    assert drawn == here
    assert list(drawn) == list(_jobs())
    assert calls == [1]
    assert helped == forks
    assert drawing._process is None


def test_an_error_in_a_job_is_raised_by_render():
    with Drawing() as drawing, pytest.raises(ValueError, match="drawing failed"):
        drawing.render({"a.png": _fails, **_jobs()})


def test_warnings_of_a_job_are_shown_by_the_command():
    with Drawing() as drawing, pytest.warns(UserWarning, match="something to say"):
        drawn = drawing.render({"a.png": _warns, "b.png": partial(_line, 3)})
    assert drawn["a.png"] == b"x"


def test_closing_before_render_stops_the_helper_at_once():
    drawing = Drawing(["telepass.plotting.runs"])
    process = drawing._process
    drawing.close()
    assert process is None or not process.is_alive()
    assert drawing.render({"a.png": partial(_line, 3)})["a.png"].startswith(b"\x89PNG")


def test_a_job_that_does_not_pickle_is_drawn_here():
    with Drawing() as drawing:
        drawn = drawing.render({"a.png": lambda p: _line(3, p), "b.svg": partial(_line, 3)})
    assert drawn["a.png"] == figures._draw(("a.png", partial(_line, 3)))[0]
