"""Every ```python block of README.md runs as written: as a script of its own, in an empty
directory (so `if __name__ == "__main__":` guards matter, as they do for a user's script)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).parents[2] / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"),
                    flags=re.DOTALL | re.MULTILINE)


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 2
    assert any("DaskExecutor" in block for block in BLOCKS)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index, tmp_path):
    script = tmp_path / f"readme_{index}.py"
    script.write_text(BLOCKS[index], encoding="utf-8")
    proc = subprocess.run([sys.executable, script.name], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in re.findall(r'"([\w-]+\.(?:csv|png))"', BLOCKS[index]):  # files it writes
        assert (tmp_path / name).stat().st_size > 0
    if 'out="my-sweep"' in BLOCKS[index]:
        assert (tmp_path / "my-sweep" / "sweep.nc").is_file()

