"""Type stubs of graphsim's native module. Use the package's API (``graphsim.load``,
``graphsim.Model``, ...), which wraps these; they are listed for editors and checkers."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
BUILTIN_MODELS: List[str]

_Input = Union[float, Callable[[float], float], Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]

def load(
    name_or_path: str, interpreted: bool = False, lock_timeout: Optional[float] = None
) -> NativeModel: ...
def load_equations(path: str) -> NativeModel: ...
def restore_saved(bytes: bytes) -> NativeModel: ...
def restore_builtin(name: str) -> NativeModel: ...
def closest(name: str, known: Sequence[str]) -> Optional[str]: ...

class NativeModel:
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def origin(self) -> str: ...
    @property
    def path(self) -> str: ...
    def parameters(self) -> List[Tuple[str, float, str, str]]: ...
    def inputs(self) -> List[Tuple[str, str, str]]: ...
    def outputs(self) -> List[Tuple[str, str, str]]: ...
    def scenarios(self) -> List[Tuple[str, float, str, float, float]]: ...
    def modes(self) -> List[str]: ...
    def check(self) -> str: ...
    def to_toml(self) -> str: ...
    def save_equations(self, path: str) -> None: ...
    def simulate(
        self,
        scenario: Optional[str] = None,
        params: Optional[Dict[str, float]] = None,
        inputs: Optional[Dict[str, _Input]] = None,
        initial: Optional[Dict[str, float]] = None,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_step: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def sensitivity(
        self,
        parameters: List[str],
        scenario: Optional[str] = None,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_step: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def characteristic(
        self, ratios: npt.NDArray[np.float64], speed: Optional[float] = None
    ) -> Dict[str, Any]: ...
    def sweep(
        self,
        scenario: str,
        names: List[str],
        values: npt.NDArray[np.float64],
        report: Optional[List[str]] = None,
        threads: Optional[int] = None,
        t_end: Optional[float] = None,
        method: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_step: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def time_native_runs(self, scenario: str, repeats: int) -> float: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...
