"""The floor plan: no import circles, light entry points, and a README map that is the tree's."""

import subprocess
import sys

import pytest
from tests.architecture import (
    BEGIN,
    README,
    circles,
    equation_index,
    import_graph,
    module_map,
    readme_with_map,
)


def test_no_module_imports_itself_around_a_circle():
    assert circles(import_graph()) == []


def test_the_circle_finder_sees_each_kind_of_import(tmp_path):
    # a -> b at top level, b -> c inside a function, c -> a under TYPE_CHECKING, and
    # d re-exported by pkg/__init__ while d imports `from pkg import x`: two circles
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from pkg.d import y\n")
    (pkg / "a.py").write_text("from pkg.b import f\n")
    (pkg / "b.py").write_text("def f():\n    import pkg.c\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from pkg import a\n")
    (pkg / "d.py").write_text("from pkg import x\ny = 1\n")
    (pkg / "e.py").write_text("import os\nfrom pkg.d import y\n")
    assert sorted(circles(import_graph(pkg))) == [["pkg", "pkg.d"], ["pkg.a", "pkg.b", "pkg.c"]]
    (pkg / "d.py").write_text("y = 1\n")
    (pkg / "c.py").write_text("import json\n")
    assert circles(import_graph(pkg)) == []


@pytest.mark.parametrize("code", [
    "import telepass; telepass.load_scenario('paper')",
    "import telepass.sim.result",
    "from telepass.cli.main import app\n"
    "try:\n    app(['--help'])\nexcept SystemExit:\n    pass",
])
def test_entry_points_load_neither_numba_nor_scipy(code):
    probe = code + "\nimport sys\nprint(sorted(m for m in ('numba', 'scipy') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_readme_map_is_the_trees():
    text = README.read_text(encoding="utf-8")
    assert BEGIN in text
    assert readme_with_map(text) == text, "run `python -m tests.architecture`"


def test_map_lists_every_folder_and_equation_home():
    text = module_map()
    for folder in ("config/", "controllers/", "sim/", "metrics/", "analysis/", "studies/",
                   "io/", "plotting/", "realtime/", "cli/"):
        assert f"  {folder} " in text
    index = equation_index()
    assert "sim.tdpc.modulated_damping" in index[16]  # the damper, eq. (16)
    assert "analysis.bounds.absolute_stability_bound" in index[5]
