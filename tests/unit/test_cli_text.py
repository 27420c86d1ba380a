"""User text shown through rich stays as it is: a scenario name, a path or a key holding
`[/x]`, `[bold]` or an emoji code such as `:b:` neither crashes a table, a progress bar or a
summary nor is interpreted."""


import pytest
from typer.testing import CliRunner

from telepass.cli.main import app
from telepass.config.loading import builtin_text

runner = CliRunner()
NAME = "p[/x] [bold]b[/bold] :b:"
PAPER_TOML = builtin_text("paper")


@pytest.fixture
def scenario(tmp_path):
    """A short paper scenario named NAME, in a folder whose name holds markup too."""
    folder = tmp_path / "in[bold]"
    folder.mkdir()
    path = folder / "s:b:.toml"
    path.write_text(PAPER_TOML.replace('name = "paper"', f'name = "{NAME}"')
                    .replace("duration = 15.0", "duration = 1.0")
                    .replace("start = 7.8", "start = 0.5"))
    return path


def _out(tmp_path):
    (tmp_path / "d[").mkdir(exist_ok=True)
    return tmp_path / "d[" / "o] :b:"  # the path .../d[/o] :b:


def _ok(args):
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    return result


def _text(output: str) -> str:
    """`output` with rich's line wrapping undone."""
    return " ".join(output.split())


def test_run_table_and_summary(scenario, tmp_path):
    out = _out(tmp_path)
    result = _ok(["run", str(scenario), "--tdpc", "none", "--out", str(out)])
    assert f"telepass run: {NAME}" in result.stdout
    assert f"written to {out}/" in result.stdout
    assert (out / "metrics.json").exists()


def test_sweep_progress_bar_and_summary(scenario, tmp_path):
    out = _out(tmp_path)
    result = _ok(["sweep", str(scenario), "--grid", "controller.kv=70,80", "--tdpc", "none",
                  "--out", str(out)])
    assert f"sweep {NAME}" in result.stderr  # the progress bar's label
    assert f"written to {out}/sweep.nc" in _text(result.stdout)


def test_design_and_complementarity_summaries(scenario, tmp_path):
    out = _out(tmp_path)
    assert f"telepass design: {NAME}" in _ok(["design", str(scenario)]).stdout
    result = _ok(["complementarity", str(scenario), "--ke", "300,3000", "--mu-lambda", "0.3",
                  "--out", str(out)])
    assert f"complementarity {NAME}" in result.stderr
    assert f"written to {out}/" in result.stdout


def test_reproduce_summary(tmp_path):
    out = _out(tmp_path)
    assert f"written to {out}/" in _ok(["reproduce", "--out", str(out)]).stdout


def test_errors_show_keys_and_paths_as_given(scenario):
    result = runner.invoke(app, ["run", str(scenario), "--set", "controller.kp[/x]=1"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "telepass: error: --set: controller.kp[/x]: unknown key"


def test_a_dollar_in_the_name_is_not_mathtext_in_the_figures(scenario, tmp_path):
    path = scenario.with_name("dollar.toml")
    path.write_text(scenario.read_text().replace(NAME, r"a $\\frac{$ b"))
    out = tmp_path / "fig"
    _ok(["run", str(path), "--tdpc", "none", "--out", str(out)])
    _ok(["design", str(path), "--out", str(out)])
    assert (out / "figure-none.png").exists() and (out / "design-bound.png").exists()
