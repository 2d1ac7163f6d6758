"""Type stubs of the extension module (apps/python/src). Units are SI: radians, metres, seconds."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
_Vec = Union[npt.ArrayLike, Sequence[float]]
_F64 = npt.NDArray[np.float64]

__version__: str

class SynhandError(Exception):
    """Base class of synhand's errors."""

class ConfigError(SynhandError):
    """A config (or a plugin's section of it) is wrong; the message names the file, line and field."""

class StepError(SynhandError):
    """A step refused its input (wrong length, NaN, out of range) or a stage failed; no command was
    produced and the pipeline stays usable."""

class HandError(SynhandError):
    """A hand model is wrong or was asked something it cannot answer."""

class SynergyError(SynhandError):
    """A synergy source, its data or its model is wrong."""

class NodeError(SynhandError):
    """The runtime (a node's iceoryx2 services) failed or refused."""

class Config:
    """A parsed config. Relative paths inside it are relative to the config file."""

    @staticmethod
    def load(path: _Path) -> Config: ...
    @staticmethod
    def parse(text: str, path: Optional[_Path] = None) -> Config: ...
    @staticmethod
    def shipped(name: str) -> Config:
        """A config shipped with synhand (see shipped_configs()), embedded in the package."""
    @property
    def path(self) -> str: ...
    @property
    def hand_id(self) -> str: ...
    @property
    def plugins(self) -> tuple[str, str, str, str]:
        """(source hand, synergy method, mapping, target hand)."""
    def resolved(self) -> str:
        """The config with every default filled in, as TOML."""

def shipped_configs() -> list[str]: ...

class Hand:
    """A hand model; postures are actuator values."""

    @property
    def name(self) -> str: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def actuator_names(self) -> list[str]: ...
    @property
    def n_actuators(self) -> int: ...
    @property
    def limits(self) -> _F64:
        """(n_actuators, 2): lower, upper."""
    @property
    def joint_limits(self) -> _F64: ...
    @property
    def couplings(self) -> list[dict[str, Any]]:
        """Per joint: joint, kind, actuator, multiplier, offset, mimic."""
    @property
    def reference_point_names(self) -> list[str]: ...
    @property
    def reference_points(self) -> list[dict[str, Any]]: ...
    @property
    def link_names(self) -> list[str]: ...
    def joint_positions(self, q: _Vec) -> _F64: ...
    def reference_positions(self, q: _Vec) -> _F64:
        """(n_points, 3), metres, base frame."""
    def reference_jacobian(self, q: _Vec) -> _F64:
        """(3 n_points, n_actuators)."""
    def link_kinematics(self, q: _Vec, link: str) -> tuple[_F64, _F64]:
        """4x4 pose and (6, n_actuators) spatial Jacobian of a link."""
    def clamp(self, q: _Vec) -> tuple[_F64, int]: ...

def hand(what: _Path) -> Hand:
    """A hand by registered name, a .urdf path, or a config (its target hand)."""

def plugins() -> dict[str, dict[str, str]]: ...

class Pipeline:
    """input -> synergy source -> source posture -> mapping -> target command (clamped)."""

    def __init__(self, config: Union[Config, _Path]) -> None: ...
    def step(self, u: _Vec, out: Optional[_F64] = None) -> _F64: ...
    def run(self, inputs: _F64) -> _F64:
        """(N, n_inputs) -> (N, n_actuators), with the GIL released."""
    def reset(self) -> None: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def input_ranges(self) -> _F64: ...
    @property
    def input_kind(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def mapping(self) -> str: ...
    @property
    def actuator_names(self) -> list[str]: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def limits(self) -> _F64: ...
    @property
    def source_hand(self) -> Hand: ...
    @property
    def target_hand(self) -> Hand: ...
    @property
    def source_posture(self) -> _F64: ...
    @property
    def synergy_coordinates(self) -> _F64: ...
    @property
    def dt(self) -> float: ...
    @property
    def clamped(self) -> int: ...
    @property
    def rate_limited(self) -> int: ...

class SynergyModel:
    """A synergy source on its own: encode, decode, S, its fit, save."""

    @property
    def method(self) -> str: ...
    @property
    def hand(self) -> Hand: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def synergy_dim(self) -> int: ...
    @property
    def posture_dim(self) -> int: ...
    def decode(self, z: _Vec) -> _F64: ...
    def encode(self, posture: _Vec, within_limits: bool = False) -> _F64: ...
    def synergy_matrix(self, z: _Vec) -> _F64: ...
    def reconstruct(
        self,
        postures: npt.ArrayLike,
        names: Sequence[str],
        within_limits: bool = False,
        labels: Optional[Sequence[str]] = None,
        degrees: bool = False,
    ) -> dict[str, Any]:
        """errors_rad, xi_rad, xi_deg (Xu et al., Eq. 18), within_limits."""
    @property
    def fit_report(self) -> Any: ...
    @property
    def eta(self) -> Optional[_F64]:
        """PCA: cumulative variance ratio per number of components."""
    @property
    def singular_values(self) -> Optional[_F64]: ...
    @property
    def basis(self) -> Optional[_F64]:
        """(posture_dim, synergy_dim) for linear methods."""
    @property
    def mean(self) -> Optional[_F64]: ...
    @property
    def xi(self) -> Optional[float]: ...
    def to_dict(self) -> dict[str, Any]: ...
    def save(self, path: _Path) -> None: ...

def fit_pca(
    postures: npt.ArrayLike,
    names: Sequence[str],
    hand: Union[Hand, str],
    components: int = 2,
    centre: str = "mean",
    labels: Optional[Sequence[str]] = None,
    degrees: bool = False,
) -> SynergyModel: ...
def fit_gplvm(
    postures: npt.ArrayLike,
    names: Sequence[str],
    hand: Union[Hand, str],
    latent_dim: int = 2,
    iterations: int = 500,
    gamma_bc: float = 0.001,
    interpolants: int = 0,
    centre: str = "mean",
    labels: Optional[Sequence[str]] = None,
    degrees: bool = False,
) -> SynergyModel: ...
def load_model(path: _Path) -> SynergyModel: ...
def synergy_source(config: Union[Config, _Path]) -> SynergyModel: ...
def play(program: _Path, config: Union[Config, _Path]) -> dict[str, Any]:
    """commands, source_postures, t, actuator_names, steps, clamped_steps, contacts."""
def grasps(config: Union[Config, _Path]) -> dict[str, _F64]: ...
def fidelity(
    config: Union[Config, _Path], synergies: int = 3, duration: float = 0.5, amplitude: float = 0.5
) -> dict[str, Any]: ...

class Motion:
    """What a Python mapping sees at one step."""

    posture: _F64
    velocity: _F64
    z: _F64
    z_velocity: _F64
    synergy_matrix: Optional[_F64]
    dt: float

def register_synergy(name: str, cls: type, description: Optional[str] = None) -> None: ...
def register_mapping(name: str, cls: type, description: Optional[str] = None) -> None: ...
def unregister(name: str) -> bool: ...
def registered() -> dict[str, list[str]]: ...

class Sender:
    """Publishes inputs to a running node (synhand run)."""

    def __init__(self, config: Union[Config, _Path], wait: float = 10.0) -> None: ...
    def send(self, u: _Vec, check: bool = True) -> int: ...
    @property
    def input_names(self) -> Optional[list[str]]: ...
    def __len__(self) -> int: ...

class Monitor:
    """Subscribes to a node's commands, postures and status and the hand's joint states."""

    def __init__(self, config: Union[Config, _Path]) -> None: ...
    def poll(self) -> list[dict[str, Any]]: ...
    def wait_command(self, timeout: float = 5.0, seq: int = 0) -> Optional[dict[str, Any]]: ...
    @property
    def command(self) -> Optional[dict[str, Any]]: ...
    @property
    def posture(self) -> Optional[_F64]: ...
    @property
    def state(self) -> Optional[dict[str, Any]]: ...
    @property
    def status(self) -> Optional[dict[str, Any]]: ...
    @property
    def hand_id(self) -> str: ...
    @property
    def tracking_error(self) -> Optional[float]: ...

def cli(argv: list[str]) -> int: ...
