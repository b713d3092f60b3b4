"""Type stubs of the Python package aris (the native module aris._aris and its wrappers)."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class ArisError(ValueError):
    """A model, study or request at fault, or a result aris cannot trust (CLI's message)."""

class Model:
    """A validated model with its parameters; made by :func:`load`. Picklable."""

    @property
    def label(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def changes(self) -> List[Tuple[str, float]]: ...
    @property
    def kind(self) -> str: ...
    @property
    def title(self) -> Optional[str]: ...
    def channels(self) -> List[str]: ...
    def default_channels(self) -> List[str]: ...
    def inputs(self) -> List[str]: ...
    def units(self) -> Dict[str, str]: ...
    def tune(self, target_hz: Optional[float] = None) -> Dict[str, Any]: ...
    def modes(self) -> Dict[str, Any]: ...
    def zeros(
        self, channel: Optional[str] = None, input: Optional[str] = None
    ) -> List[Dict[str, Any]]: ...
    def frf(
        self,
        freqs: npt.ArrayLike,
        channels: Union[None, str, Sequence[str]] = None,
        input: Optional[str] = None,
    ) -> npt.NDArray[np.complex128]: ...
    def time(
        self,
        freq: Optional[float] = None,
        amplitude: float = 1000.0,
        duration: Optional[float] = None,
        dt: Optional[float] = None,
        from_rest: bool = False,
        channels: Union[None, str, Sequence[str]] = None,
        rotor: bool = False,
        rotor_rpm: Optional[float] = None,
        blades: Optional[int] = None,
        harmonics: Optional[Sequence[float]] = None,
    ) -> Dict[str, Any]: ...
    def matrices(self) -> Dict[str, Any]: ...
    def parameters(self) -> List[Dict[str, Any]]: ...
    def metrics(self) -> List[Tuple[str, str, str]]: ...
    def __getitem__(self, path: str) -> float: ...
    def __setitem__(self, path: str, value: float) -> None: ...
    def __contains__(self, path: str) -> bool: ...
    def study(self, spec: Union[str, Dict[str, Any]]) -> Dict[str, Any]: ...
    def sweep(
        self,
        parameter: str,
        values: Any,
        metrics: Sequence[str],
        parameter2: Optional[str] = None,
        values2: Any = None,
        *,
        requirements: Sequence[str] = (),
        rotor: Optional[Dict[str, Any]] = None,
        as_frame: bool = False,
    ) -> Any: ...
    def monte_carlo(
        self,
        parameters: Union[Dict[str, Dict[str, Any]], Sequence[Dict[str, Any]]],
        metrics: Sequence[str],
        *,
        requirements: Sequence[str] = (),
        samples: int = 1000,
        seed: int = 0,
        sampling: str = "plain",
        rotor: Optional[Dict[str, Any]] = None,
        as_frame: bool = False,
    ) -> Any: ...
    def sensitivity(
        self,
        metrics: Sequence[str],
        parameters: Optional[Sequence[str]] = None,
        *,
        rotor: Optional[Dict[str, Any]] = None,
        as_frame: bool = False,
    ) -> Any: ...
    def report(self, directory: Union[str, "os.PathLike[str]"]) -> None: ...

def load(
    path_or_toml: Union[str, "os.PathLike[str]"], *, base_dir: Optional[str] = None
) -> Model: ...
