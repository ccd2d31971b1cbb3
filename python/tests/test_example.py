"""The example script (the paper's Fig. 4 and 5 with matplotlib) runs and writes them."""

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_figures.py"


def test_the_example_writes_the_papers_figures(out_dir):
    done = subprocess.run([sys.executable, str(EXAMPLE), str(out_dir)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for name in ("fig4_speeds.png", "fig5_efficiency.png"):
        written = out_dir / name
        assert written.stat().st_size > 10_000, name
        assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "coupling point" in done.stdout
