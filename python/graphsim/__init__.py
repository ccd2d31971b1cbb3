"""graphsim from Python: linear-graph models of multi-domain physical systems, their
equations derived symbolically, simulated by compiled Rust with numpy results.

>>> import graphsim
>>> tc = graphsim.load("torque_converter")           # a built-in model: generated code
>>> run = tc.simulate("paper-forward")
>>> run["omega_t"][-1]                               # doctest: +SKIP
>>> graphsim.load("my_model.toml").simulate("step")  # a model file: derived once, interpreted

Runs release the GIL; their results are numpy arrays the simulator's own columns were
moved into. Deriving a model file's equations uses symbolica, which graphsim runs behind
a machine-wide lock (see ``graphsim.SYMBOLICA_TERMS``); a saved equations file
(``Model.save_equations``, ``graphsim.load_equations``) runs anywhere with no derivation.
"""

from __future__ import annotations

import math
import os
from typing import (
    Any,
    Callable,
    Dict,
    Iterable,
    Iterator,
    List,
    Mapping,
    NamedTuple,
    Optional,
    Sequence,
    Tuple,
    Union,
)

# Symbolica prints a banner on stdout when it starts unless told not to; in a notebook
# or a script's output it would be noise. graphsim says what matters of its terms once,
# on stderr, instead.
os.environ.setdefault("SYMBOLICA_HIDE_BANNER", "1")

import numpy as np

from . import _graphsim
from ._errors import (
    Diagnostic,
    Within,
    GraphsimError,
    LockTimeout,
    ModelError,
    SettingError,
    SimulationError,
    UnknownNameError,
)

__version__: str = _graphsim.__version__
BUILTIN_MODELS: Tuple[str, ...] = tuple(_graphsim.BUILTIN_MODELS)

SYMBOLICA_TERMS = """\
graphsim derives equations with symbolica (https://symbolica.io), which is
source-available, not open source. Unlicensed, it is for non-commercial use only and one
process per machine may use it at a time. graphsim only derives in graphsim.load() of a
model file (or interpreted=True); it takes an exclusive lock on
$TMPDIR/graphsim-symbolica.lock first (GRAPHSIM_SYMBOLICA_LOCK names another file), so
derivations in several processes queue instead of failing, and a process that waits
says for whom on stderr. Built-in models, saved equations files and unpickled models
(Dask workers) never start symbolica. Runtime rights are not included: anything beyond
non-commercial use needs a symbolica license of your own."""

__all__ = [
    "BUILTIN_MODELS",
    "Characteristic",
    "CheckReport",
    "Diagnostic",
    "Within",
    "Event",
    "GraphsimError",
    "Input",
    "LockTimeout",
    "Model",
    "ModelError",
    "Output",
    "Parameter",
    "Run",
    "Samples",
    "Scenario",
    "SettingError",
    "SimulationError",
    "Stats",
    "SYMBOLICA_TERMS",
    "UnknownNameError",
    "load",
    "load_equations",
    "samples",
    "sweep",
]

InputValue = Union[float, Callable[[float], float], Tuple[Sequence[float], Sequence[float]]]
"""An input for one run: a number, a function of time, or a ``(times, values)`` table
(linear between its points, its first and last values held outside them; the run steps
onto each of its times)."""


class Parameter(NamedTuple):
    name: str
    value: float
    """In SI units (radians for an angle the model file gives in degrees)."""
    unit: str
    description: str


class Input(NamedTuple):
    name: str
    unit: str
    description: str


class Output(NamedTuple):
    name: str
    unit: str
    description: str


class Scenario(NamedTuple):
    name: str
    t_end: float
    method: str
    rtol: float
    atol: float


class Event(NamedTuple):
    """A mode switch (``element`` the two-mode edge's id or the switch's name) or the
    stop (``element`` None)."""

    time: float
    element: Optional[str]
    from_mode: str
    to_mode: str


class Stats(NamedTuple):
    accepted_steps: int
    rejected_steps: int
    rate_evaluations: int
    #: Jacobian evaluations, each with a sparse factorization (implicit methods only).
    factorizations: int


def _unknown(kind: str, name: str, known: Sequence[str]) -> UnknownNameError:
    return UnknownNameError(
        f"there is no {kind} `{name}`; the {kind}s are {', '.join(known)}",
        kind=kind,
        name=name,
        known=known,
        suggestion=_graphsim.closest(name, list(known)),
    )


def _pandas():
    try:
        import pandas
    except ImportError as e:
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    return pandas


class Run:
    """A finished run: ``t`` and every output as numpy arrays, by name.

    ``run["omega_t"]`` is an output at every sample; ``run.outputs`` lists them.
    The samples are the output grid's when the run has one (``output_step``), else
    every accepted step and both sides of every event.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.scenario: str = raw["scenario"]
        self.t: np.ndarray = raw["t"]
        self.outputs: List[str] = raw["names"]
        self._columns: Dict[str, np.ndarray] = dict(zip(raw["names"], raw["columns"]))
        self._mode_index: np.ndarray = raw["mode_index"]
        self.mode_names: List[str] = raw["mode_names"]
        self.events: List[Event] = [Event(*e) for e in raw["events"]]
        self.stats = Stats(**raw["stats"])

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._columns[name]
        except KeyError:
            raise _unknown("output", name, self.outputs) from None

    def __contains__(self, name: object) -> bool:
        return name in self._columns

    def __iter__(self) -> Iterator[str]:
        return iter(self.outputs)

    def __len__(self) -> int:
        return len(self.t)

    def keys(self) -> List[str]:
        return list(self.outputs)

    @property
    def modes(self) -> np.ndarray:
        """The mode's name at each sample."""
        return np.asarray(self.mode_names, dtype=object)[self._mode_index]

    @property
    def mode_index(self) -> np.ndarray:
        """The mode at each sample, as an index into ``mode_names``."""
        return self._mode_index

    def final(self, name: str) -> float:
        """An output's value at the end of the run."""
        return float(self[name][-1])

    def switches(self) -> List[Event]:
        """The mode switches, without the stop."""
        return [e for e in self.events if e.element is not None]

    def sensitivity(self, state: str, parameter: str) -> np.ndarray:
        """∂state/∂parameter at each sample, in a run of ``Model.sensitivity``."""
        return self[f"d({state})/d({parameter})"]

    def to_pandas(self):
        """The run as a pandas DataFrame: ``t``, every output, and ``mode``."""
        pandas = _pandas()
        frame = pandas.DataFrame({"t": self.t, **self._columns})
        frame["mode"] = self.modes
        return frame

    def __repr__(self) -> str:
        return (
            f"<graphsim.Run of {self.scenario!r}: {len(self.t)} samples to t = {self.t[-1]:g}, "
            f"{len(self.outputs)} outputs, {len(self.switches())} switches>"
        )


class Characteristic:
    """A steady characteristic over speed ratios: torque ratio, capacity factor (rpm per
    √(N·m)), efficiency and both torques as numpy arrays, each output of the model at
    each steady state, the mode there, and where the operating mode changes."""

    COLUMNS = (
        "speed_ratio",
        "torque_ratio",
        "capacity_factor",
        "efficiency",
        "input_torque",
        "output_torque",
    )

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.input_speed: float = raw["input_speed"]
        for name in self.COLUMNS:
            setattr(self, name, raw[name])
        self.mode: List[str] = raw["mode"]
        self.outputs: Dict[str, np.ndarray] = dict(zip(raw["output_names"], raw["outputs"]))
        self.transitions: List[Tuple[float, str, str]] = raw["transitions"]
        """Each speed ratio where the operating mode changes, with the modes either side."""
        self.unresolved: List[float] = raw["unresolved"]
        """Speed ratios where no mode has a steady state that holds."""
        self.no_torque_from: Optional[float] = raw["no_torque_from"]
        """The first ratio where the input shaft no longer drives; the map ends there."""

    speed_ratio: np.ndarray
    torque_ratio: np.ndarray
    capacity_factor: np.ndarray
    efficiency: np.ndarray
    input_torque: np.ndarray
    output_torque: np.ndarray

    @property
    def coupling_point(self) -> Optional[float]:
        """The speed ratio of the first mode change (a torque converter's coupling point)."""
        return self.transitions[0][0] if self.transitions else None

    @property
    def stall(self) -> Dict[str, float]:
        """The first point of the map (speed ratio 0 for the default ratios): stall."""
        return {name: float(getattr(self, name)[0]) for name in self.COLUMNS}

    def __len__(self) -> int:
        return len(self.speed_ratio)

    def to_pandas(self):
        pandas = _pandas()
        columns = {name: getattr(self, name) for name in self.COLUMNS}
        columns.update({k: v for k, v in self.outputs.items() if k not in columns})
        frame = pandas.DataFrame(columns)
        frame["mode"] = self.mode
        return frame


class ModeInfo(NamedTuple):
    name: str
    elements: Dict[str, str]
    """Each two-mode element's or switch's mode in this mode."""
    states: List[str]


class CheckReport:
    """What checking a model found: its tree, states, modes and diagnostics
    (the data of ``graphsim check --json``, which ``raw`` holds whole)."""

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.raw = raw
        self.valid: bool = raw["valid"]
        self.diagnostics: List[Diagnostic] = [Diagnostic.from_json(d) for d in raw["diagnostics"]]
        self.tree: List[str] = raw.get("tree", [])
        """The ids of the tree's branches."""
        self.cotree: List[str] = raw.get("cotree", [])
        """The ids of the chords."""
        self.states: List[str] = [s["name"] for s in raw.get("states", [])]
        self.modes: List[ModeInfo] = [
            ModeInfo(m["name"], m["elements"], [s["name"] for s in m["states"]])
            for m in raw.get("modes", [])
        ]
        self.edges: List[Dict[str, Any]] = raw.get("edges", [])
        self.nodes: List[Dict[str, Any]] = raw.get("nodes", [])

    def __repr__(self) -> str:
        return (
            f"<graphsim.CheckReport valid={self.valid}: {len(self.tree)} branches, "
            f"{len(self.cotree)} chords, {len(self.states)} states, {len(self.modes)} modes, "
            f"{len(self.diagnostics)} diagnostics>"
        )


def _settings(t_end, method, rtol, atol, output_step) -> Dict[str, Any]:
    """The solver settings a call changes, as the native module takes them."""
    given = dict(t_end=t_end, method=method, rtol=rtol, atol=atol, output_step=output_step)
    return {k: v for k, v in given.items() if v is not None}


def _input_value(name: str, value: Any) -> Any:
    if isinstance(value, tuple):
        if len(value) != 2:
            raise SettingError(f"inputs[{name!r}]: a table is a (times, values) pair")
        times, values = value
        try:
            return (
                np.ascontiguousarray(times, dtype=np.float64),
                np.ascontiguousarray(values, dtype=np.float64),
            )
        except (TypeError, ValueError) as e:
            raise SettingError(f"inputs[{name!r}]: a table's times and values must be numbers ({e})") from None
    return value


class Model:
    """A model loaded by ``graphsim.load`` or ``graphsim.load_equations``.

    ``path`` says how it runs: ``"generated"`` (the compiled simulator of a built-in
    model) or ``"interpreted"`` (the equations IR through graphsim's interpreter).
    Models pickle: a built-in one by name, any other with its equations, so that a
    process that unpickles it (a Dask worker) needs no derivation and no symbolica.
    """

    def __init__(self, native: Any) -> None:
        self._native = native

    def __reduce__(self):
        return (Model, (self._native,))

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def description(self) -> str:
        return self._native.description

    @property
    def path(self) -> str:
        return self._native.path

    @property
    def execution(self) -> Optional[str]:
        """How an interpreted model runs its tapes: ``"compiled"`` (machine code once a
        tape has run 5000 times, the same results to the bit) or ``"interpreted"`` (the
        register interpreter throughout), as ``GRAPHSIM_EXECUTION`` said when the model
        was loaded; ``None`` for generated code."""
        return self._native.execution

    @property
    def parameters(self) -> Dict[str, Parameter]:
        """Every parameter by name, with its default value in SI units."""
        return {p[0]: Parameter(*p) for p in self._native.parameters()}

    @property
    def inputs(self) -> Dict[str, Input]:
        return {u[0]: Input(*u) for u in self._native.inputs()}

    @property
    def outputs(self) -> Dict[str, Output]:
        """Every output by name, in the simulator's order."""
        return {o[0]: Output(*o) for o in self._native.outputs()}

    @property
    def scenarios(self) -> Dict[str, Scenario]:
        """Every scenario by name, with its end time and solver settings."""
        return {s[0]: Scenario(*s) for s in self._native.scenarios()}

    @property
    def modes(self) -> List[str]:
        return self._native.modes()

    def check(self) -> CheckReport:
        """The tree, states, modes and diagnostics of the model."""
        import json

        return CheckReport(json.loads(self._native.check()))

    def to_toml(self) -> str:
        """The model as a model file (includes joined in)."""
        return self._native.to_toml()

    def save_equations(self, path: Union[str, os.PathLike]) -> None:
        """Writes the model with its derived equations to ``path`` (JSON), for
        ``graphsim.load_equations`` where no derivation (and no symbolica) is wanted.
        Only a model that runs interpreted has them in this process."""
        self._native.save_equations(os.fspath(path))

    def simulate(
        self,
        scenario: Optional[str] = None,
        *,
        params: Optional[Mapping[str, float]] = None,
        inputs: Optional[Mapping[str, InputValue]] = None,
        initial: Optional[Mapping[str, float]] = None,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_step: Optional[float] = None,
    ) -> Run:
        """Runs a scenario (the model's first when ``scenario`` is None) with some of its
        parameters (SI units), inputs, initial states, end time or solver settings
        changed for this run. ``method`` is ``"rkf45"``, ``"dopri5"``, ``"ros2"`` or ``"ros34pw2"``.

        An input is a number, a function of ``t`` (called with the GIL taken, so a
        pure-numpy or table input runs faster), or a ``(times, values)`` table: linear
        between its points, its first value held before it and its last after it (a
        scenario table with ``extrapolation = "hold"``); the run steps onto each of its
        times, as it does onto a scenario table's.

        Raises ``UnknownNameError`` for a name the model does not have (listing the
        valid ones), ``SettingError`` for a value that cannot be used, and
        ``SimulationError`` (with ``t``, ``mode`` and ``state``) when the run fails.
        """
        converted = (
            None if inputs is None else {k: _input_value(k, v) for k, v in inputs.items()}
        )
        raw = self._native.simulate(
            scenario,
            None if params is None else dict(params),
            converted,
            None if initial is None else dict(initial),
            _settings(t_end, method, rtol, atol, output_step),
        )
        return Run(raw)

    def sensitivity(
        self,
        parameters: Sequence[str],
        scenario: Optional[str] = None,
        *,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_step: Optional[float] = None,
    ) -> Run:
        """Runs a scenario with ∂state/∂parameter integrated along for each named
        parameter (per SI unit), across mode switches: the outputs gain
        ``d(state)/d(parameter)`` columns (``run.sensitivity(state, parameter)``)."""
        if isinstance(parameters, str):
            parameters = [parameters]
        raw = self._native.sensitivity(
            list(parameters), scenario, _settings(t_end, method, rtol, atol, output_step)
        )
        return Run(raw)

    def characteristic(
        self,
        ratios: Optional[Sequence[float]] = None,
        *,
        speed: Optional[float] = None,
    ) -> Characteristic:
        """The steady characteristic of a model with a ``[characteristic]`` table at the
        speed ratios ``ratios`` (default 0 to 1 in 101 points, as the CLI) and input
        speed ``speed`` in rad/s (default: the model's ``input_speed``)."""
        points = np.linspace(0.0, 1.0, 101) if ratios is None else ratios
        raw = self._native.characteristic(np.ascontiguousarray(points, dtype=np.float64), speed)
        return Characteristic(raw)

    def __repr__(self) -> str:
        return f"<graphsim.Model {self.name!r} ({self.path})>"


def load(
    name_or_path: Union[str, os.PathLike],
    *,
    interpreted: bool = False,
    lock_timeout: Optional[float] = None,
    strict_units: bool = False,
) -> Model:
    """A model file, or a built-in model by name (``graphsim.BUILTIN_MODELS``).

    A built-in model runs its generated code (``interpreted=True`` runs its equations
    IR instead). A model file is read, checked, its equations derived once per process
    and run through the interpreter. Raises ``ModelError`` with ``.diagnostics``.

    Deriving uses symbolica, behind graphsim's machine-wide lock (``SYMBOLICA_TERMS``):
    while another process derives, this one says so on stderr and waits, as long as it
    takes or ``lock_timeout`` seconds (``GRAPHSIM_LOCK_TIMEOUT``), then raises
    ``LockTimeout``.

    ``GRAPHSIM_EXECUTION=interpreted`` keeps an interpreted model's tapes in the
    register interpreter instead of compiling them (``Model.execution``); any value but
    that and ``compiled`` raises ``SettingError``.

    Unit findings (an unknown unit, a dimension its equation does not take) are
    warnings in ``Model.check().diagnostics``; ``strict_units=True`` raises
    ``ModelError`` for them, as ``graphsim check --strict-units`` does.
    """
    return Model(
        _graphsim.load(os.fspath(name_or_path), interpreted, lock_timeout, strict_units)
    )


def load_equations(path: Union[str, os.PathLike]) -> Model:
    """A model saved with ``Model.save_equations``: runs interpreted with no derivation
    and no symbolica."""
    return Model(_graphsim.load_equations(os.fspath(path)))


class Samples:
    """Runs given one by one: each row of equal-length columns is one run."""

    def __init__(self, columns: Mapping[str, Sequence[float]]) -> None:
        self.names: List[str] = list(columns)
        arrays = [np.asarray(columns[n], dtype=np.float64) for n in self.names]
        lengths = {a.shape for a in arrays}
        if len(lengths) > 1 or any(a.ndim != 1 for a in arrays):
            raise SettingError("samples: every column must be one-dimensional and of one length")
        self.values = (
            np.column_stack(arrays) if arrays else np.empty((1, 0), dtype=np.float64)
        )


def samples(**columns: Sequence[float]) -> Samples:
    """Runs given one by one (Monte Carlo draws, a design of experiments):
    ``graphsim.samples(Rp=draws_a, Rt=draws_b)`` is one run per row."""
    return Samples(columns)


def _grid(axes: Mapping[str, Sequence[float]]) -> Samples:
    """Every combination of the axes' values, the last varying fastest (as the CLI's
    repeated ``--param``)."""
    names = list(axes)
    values = [np.asarray(axes[n], dtype=np.float64).ravel() for n in names]
    if not names:
        return Samples({})
    mesh = np.meshgrid(*values, indexing="ij")
    return Samples({n: m.ravel() for n, m in zip(names, mesh)})


def _sweep_chunk(native: Any, scenario: str, names: List[str], values: np.ndarray,
                 report: Optional[List[str]], settings: Dict[str, Any]) -> Dict[str, Any]:
    """One chunk of a sweep's runs, on one thread (a Dask task)."""
    return native.sweep(scenario, names, values, report, 1, settings)


_SUMMARY_LISTS = ("status", "final_mode", "switch_times")
_SUMMARY_ARRAYS = ("t_final", "switches", "steps")


def _joined(chunks: List[Dict[str, Any]]) -> Dict[str, Any]:
    first = chunks[0]
    out: Dict[str, Any] = {}
    for key in _SUMMARY_LISTS:
        out[key] = [x for c in chunks for x in c[key]]
    for key in _SUMMARY_ARRAYS:
        out[key] = np.concatenate([c[key] for c in chunks])
    out["report"] = first["report"]
    out["finals"] = [
        np.concatenate([c["finals"][k] for c in chunks]) for k in range(len(first["report"]))
    ]
    return out


def sweep(
    model: Model,
    scenario: str,
    grid_or_samples: Union[Mapping[str, Sequence[float]], Samples, Any],
    *,
    report: Optional[Sequence[str]] = None,
    client: Any = None,
    chunk_size: Optional[int] = None,
    threads: Optional[int] = None,
    t_end: Optional[float] = None,
    method: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    output_step: Optional[float] = None,
    as_frame: Optional[bool] = None,
):
    """One scenario over many parameter sets; one summary row per run.

    ``grid_or_samples`` is a dict of parameter name to values (a grid: every
    combination runs, the last parameter varying fastest), or ``graphsim.samples(...)``
    or a pandas DataFrame (one run per row). ``report`` names the outputs whose final
    values are reported (default: every output).

    Without ``client`` the runs go to ``threads`` local threads (default: every core),
    as ``graphsim sweep`` does. With a ``dask.distributed.Client`` they are split into
    chunks of ``chunk_size`` runs (default: four chunks per worker thread), the model
    is sent to every worker once (built-in models by name, others with their
    equations, so workers never derive), and the summaries are gathered in order: the
    result equals the local sweep's exactly.

    Returns a pandas DataFrame (when pandas is installed and ``as_frame`` is not
    False) or a dict of numpy arrays and lists, with the columns of ``graphsim
    sweep``'s CSV: ``run``, each parameter, ``status`` ("ok" or "failed: why"),
    ``t_final``, ``final_mode``, ``switches``, ``switch_times``, ``steps`` and
    ``final_<output>``.
    """
    if isinstance(grid_or_samples, Samples):
        chosen = grid_or_samples
    elif hasattr(grid_or_samples, "columns") and hasattr(grid_or_samples, "to_numpy"):
        chosen = Samples({str(c): grid_or_samples[c].to_numpy() for c in grid_or_samples.columns})
    elif isinstance(grid_or_samples, Mapping):
        chosen = _grid(grid_or_samples)
    else:
        raise SettingError(
            "grid_or_samples must be a dict of parameter values (a grid), "
            "graphsim.samples(...) or a pandas DataFrame"
        )
    names, values = chosen.names, np.ascontiguousarray(chosen.values)
    settings = _settings(t_end, method, rtol, atol, output_step)
    reported = None if report is None else list(report)
    native = model._native
    if client is None:
        summary = native.sweep(scenario, names, values, reported, threads, settings)
    else:
        summary = _sweep_on_dask(client, native, scenario, names, values, reported, settings, chunk_size)
    return _summary_table(names, values, summary, as_frame)


def _sweep_on_dask(client, native, scenario, names, values, reported, settings, chunk_size):
    # The first chunk runs here: a bad scenario, name or setting is raised at once, as
    # the local sweep raises it, instead of from a worker.
    runs = len(values)
    if chunk_size is None:
        workers = max(1, sum(client.nthreads().values()))
        chunk_size = max(1, math.ceil(runs / (4 * workers)))
    if chunk_size < 1:
        raise SettingError(f"chunk_size {chunk_size} must be at least 1")
    native.sweep(scenario, names, values[:0], reported, 1, settings)
    shared = client.scatter(native, broadcast=True)
    starts = range(0, runs, chunk_size)
    futures = [
        client.submit(
            _sweep_chunk, shared, scenario, names, values[s:s + chunk_size], reported, settings,
            pure=False,
        )
        for s in starts
    ]
    chunks = client.gather(futures)
    if not chunks:
        return native.sweep(scenario, names, values, reported, 1, settings)
    return _joined(chunks)


def _summary_table(names, values, summary, as_frame):
    columns: Dict[str, Any] = {"run": np.arange(1, len(values) + 1)}
    for k, name in enumerate(names):
        columns[name] = values[:, k]
    for key in ("status", "t_final", "final_mode", "switches", "switch_times", "steps"):
        columns[key] = summary[key]
    for name, column in zip(summary["report"], summary["finals"]):
        columns[f"final_{name}"] = column
    if as_frame is False:
        return columns
    try:
        import pandas
    except ImportError:
        if as_frame:
            raise ImportError("as_frame=True needs pandas: pip install pandas") from None
        return columns
    return pandas.DataFrame(columns)
