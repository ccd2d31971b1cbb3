"""The example script (the paper's Fig. 4 and 5 with matplotlib) runs, reports the paper's
coupling point, and draws its curves where the physics puts them."""

import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_figures.py"

# matplotlib's default cycle: C0 (the pump), C1 (the turbine), C2 (the efficiency).
BLUE, ORANGE, GREEN = (31, 119, 180), (255, 127, 14), (44, 160, 44)


def pixels_of(image, rgb):
    """The rows of the pixels of `image` drawn in the colour `rgb`."""
    close = np.all(np.abs(image[..., :3] - np.array(rgb) / 255) < 0.04, axis=-1)
    return np.nonzero(close)[0]


def test_the_example_writes_the_papers_figures(out_dir):
    done = subprocess.run([sys.executable, str(EXAMPLE), str(out_dir)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    # The paper's coupling point (README's table: t = 7.858 s, speed ratio 0.7449).
    found = re.search(r"coupling point: t = ([\d.]+) s, speed ratio ([\d.]+)", done.stdout)
    assert found, done.stdout
    assert abs(float(found[1]) - 7.858) < 2e-3 and abs(float(found[2]) - 0.7449) < 1e-3
    fig4 = mpimg.imread(out_dir / "fig4_speeds.png")
    pump, turbine = pixels_of(fig4, BLUE), pixels_of(fig4, ORANGE)
    assert len(pump) > 300 and len(turbine) > 300, (len(pump), len(turbine))
    # The pump turns faster than the turbine throughout a launch: its curve lies higher in
    # the picture (smaller row numbers).
    assert np.median(pump) < np.median(turbine)
    fig5 = mpimg.imread(out_dir / "fig5_efficiency.png")
    assert len(pixels_of(fig5, GREEN)) > 300
