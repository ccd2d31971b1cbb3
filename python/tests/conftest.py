"""What the tests share: this build's `graphsim` CLI (the independent path every result is
compared with), a model file written by the tests, and where outputs go."""

import os
import subprocess
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]

# The README's Fig. 2 example with a step scenario: I θ'' = F − k θ − c θ', a model file
# that is no built-in model, so it is derived and runs interpreted.
FIG2 = """
[model]
name = "fig2_file"
description = "a disk on a torsional spring and damper"

[parameters]
I = { value = 0.5, unit = "kg*m^2", description = "disk inertia" }
k = { value = 20, unit = "N*m/rad", description = "spring stiffness" }
c = { value = 0.8, unit = "N*m*s/rad", description = "damping" }

[inputs]
F = { unit = "N*m", description = "applied torque" }

[nodes]
g = { domain = "rotational", datum = true }
a = "rotational"

[[edge]]
id = "1"
type = "spring"
from = "a"
to = "g"
value = "k"

[[edge]]
id = "2"
type = "damper"
from = "a"
to = "g"
value = "c"

[[edge]]
id = "3"
type = "inertia"
from = "a"
to = "g"
value = "I"

[[edge]]
id = "5"
type = "torque_driver"
from = "g"
to = "a"
value = "F"

[variables]
omega = { edge = "3", variable = "across" }
tau_k = { edge = "1", variable = "through" }

[outputs]
omega_out = { value = "omega", unit = "rad/s" }

[scenarios.step]
inputs = { F = { step = { before = 0, after = 2, at = 0.1 } } }
initial = { omega = 0, tau_k = 0 }
stop = { t_end = 3 }
solver = { method = "dopri5", rtol = 1e-9, atol = 1e-12 }
"""


@pytest.fixture(scope="session")
def cli():
    """Runs this build's `graphsim` and returns its stdout; fails the test on an error."""
    binary = os.environ.get("GRAPHSIM_BIN")
    if not binary:
        pytest.fail("GRAPHSIM_BIN must name the graphsim CLI (generated/cli/tests/python_package.rs sets it)")

    def run(*args):
        done = subprocess.run(
            [binary, *map(str, args)], cwd=ROOT, capture_output=True, text=True
        )
        assert done.returncode == 0, f"graphsim {' '.join(map(str, args))}: {done.stderr}"
        return done.stdout

    return run


@pytest.fixture
def read_csv():
    return lambda path: pd.read_csv(path)


@pytest.fixture(scope="session")
def out_dir(tmp_path_factory):
    """Where outputs worth keeping go (under target/ in CI)."""
    chosen = os.environ.get("GRAPHSIM_PYTHON_OUT")
    path = Path(chosen) if chosen else tmp_path_factory.mktemp("out")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="session")
def fig2_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "fig2_file.toml"
    path.write_text(FIG2)
    return path
