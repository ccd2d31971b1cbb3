"""graphsim's exceptions. The native module raises these, with their attributes filled."""

from __future__ import annotations

from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple


class Diagnostic(NamedTuple):
    """One problem found in a model, placed in its file where graphsim knows the place."""

    code: str
    """A stable kebab-case name for the kind of problem (``unknown-node``, ...)."""
    severity: str
    """``"error"`` or ``"warning"``."""
    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    edges: List[str]
    """The ids of the edges involved."""
    help: Optional[str]
    within: Tuple["Within", ...] = ()
    """For an entry a component brought in: each instance it is inside, outermost
    first, with where that instance's file wrote it (``file``, ``line`` and ``column``
    are then the ``[[component]]`` entry's)."""

    @classmethod
    def from_json(cls, d: Dict[str, Any]) -> "Diagnostic":
        """One diagnostic as ``graphsim check --json`` writes it."""
        within = tuple(Within(**w) for w in d.get("within", ()))
        return cls(**{**d, "within": within})


class Within(NamedTuple):
    """An instance a diagnostic's entry is inside, and where its component file wrote it."""

    instance: str
    file: str
    line: int
    column: int


class GraphsimError(Exception):
    """The base of every exception graphsim raises."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ModelError(GraphsimError):
    """A model that does not read, check or derive.

    ``diagnostics`` lists each problem with its code, file, line, column and edges.
    """

    def __init__(self, message: str, *, diagnostics: Sequence[Dict[str, Any]] = ()) -> None:
        super().__init__(message)
        self.diagnostics: List[Diagnostic] = [Diagnostic.from_json(d) for d in diagnostics]


class SimulationError(GraphsimError):
    """A run that started and could not go on.

    ``t`` is where it stopped, ``mode`` the mode it was in, ``state`` the state there by
    name (all ``None`` when the failure has no place in time).
    """

    def __init__(
        self,
        message: str,
        *,
        t: Optional[float] = None,
        mode: Optional[str] = None,
        state: Optional[Dict[str, float]] = None,
    ) -> None:
        super().__init__(message)
        self.t = t
        self.mode = mode
        self.state = state


class UnknownNameError(GraphsimError, KeyError):
    """A scenario, parameter, input, state, output or method the model does not have.

    ``kind`` says which, ``known`` lists the valid names, ``suggestion`` is the nearest
    of them when one is near enough to be the one meant.
    """

    def __init__(
        self,
        message: str,
        *,
        kind: str,
        name: str,
        known: Sequence[str],
        suggestion: Optional[str] = None,
    ) -> None:
        if suggestion is not None and "did you mean" not in message:
            message = f"{message}; did you mean `{suggestion}`?"
        super().__init__(message)
        self.kind = kind
        self.name = name
        self.known = list(known)
        self.suggestion = suggestion


class SettingError(GraphsimError, ValueError):
    """A value given to a call that cannot be used (a negative tolerance, an end time
    before the start, a table whose times do not increase, ...)."""


class LockTimeout(GraphsimError, TimeoutError):
    """A derivation gave up waiting for symbolica's machine-wide lock (``lock_timeout``).

    ``lock`` is the lock file, ``holder`` the process id holding it when known.
    """

    def __init__(self, message: str, *, lock: str, holder: Optional[int] = None) -> None:
        super().__init__(message)
        self.lock = lock
        self.holder = holder
