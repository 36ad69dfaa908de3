"""Type stubs of the native module ``railvib._railvib`` (the compiled layer over the
railvib library). Use the wrappers in ``railvib`` (``load``, ``Vehicle``, ``System``,
``Problem``, ``Curve``) rather than these functions."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class RailvibError(Exception):
    """Base class of every railvib error."""

class ConfigError(RailvibError):
    """Bad input: the message names the file (or ``<dict>``), the key and the allowed range."""

class BuildError(RailvibError):
    """The problem could not be set up (modal analysis, receptance, AFT plan)."""

class ContinuationError(RailvibError):
    """A continuation could not start: no branch at all."""

class PostProcessingError(RailvibError):
    """Post-processing of a traced branch failed."""

Failure = Tuple[str, str, Optional[BaseException]]

class NativeProblem:
    def state(self) -> Tuple[str, str, str]: ...
    def is_vehicle(self) -> bool: ...
    def source(self) -> str: ...
    def info(self) -> Dict[str, Any]: ...
    def frc(
        self,
        single: bool,
        stability: bool,
        callback: Optional[Callable[[float, float, int], Any]] = None,
        title: str = "",
    ) -> Tuple[Dict[str, Any], Optional[Failure]]: ...
    def speed(
        self,
        from_kmh: float,
        to_kmh: float,
        single: bool,
        stability: bool,
        callback: Optional[Callable[[float, float, int], Any]] = None,
        title: str = "",
    ) -> Tuple[Dict[str, Any], Optional[Failure]]: ...
    def continuation(
        self,
        key: str,
        start: float,
        end: float,
        at: float,
        rad_s: bool,
        stability: bool,
        rebuild: bool = False,
        callback: Optional[Callable[[float, float, int], Any]] = None,
        title: str = "",
    ) -> Tuple[Dict[str, Any], Optional[Failure]]: ...
    def map(
        self,
        speed: str,
        wavelength: Optional[str] = None,
        order: Optional[str] = None,
        output: Optional[str] = None,
        measure: str = "max",
        jobs: Optional[int] = None,
    ) -> Dict[str, Any]: ...
    def modes(self) -> Dict[str, Any]: ...
    def verify(
        self,
        omega: float,
        rad_s: bool = False,
        from_rest: bool = False,
        steps: Optional[int] = None,
        periods: Optional[int] = None,
    ) -> str: ...
    def time_rust_frc(
        self, repeats: int, single: bool = False, stability: bool = True, observed: bool = False
    ) -> List[float]: ...

def load_path(path: str, overrides: Sequence[str]) -> NativeProblem: ...
def load_default(overrides: Sequence[str]) -> NativeProblem: ...
def load_dict(
    table: Dict[str, Any], file: str, base: str, overrides: Sequence[str]
) -> NativeProblem: ...
def load_state(
    text: str, file: str, base: str, overrides: Sequence[str] = ...
) -> NativeProblem: ...
def frc_csv(problem: NativeProblem, single: bool, stability: bool) -> Tuple[bytes, bytes]: ...
def matrix_rows(a: npt.NDArray[np.float64]) -> List[List[float]]: ...
