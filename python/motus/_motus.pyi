"""Type stubs of motus's native module (re-exported by ``motus``)."""

import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]

class MotusError(Exception):
    """Base class of the errors motus reports about its input."""

class ModelError(MotusError):
    """A model file or dict that cannot be used."""

class TaskError(MotusError):
    """A task file, TOML text or dict that cannot be used, or a method setting out of range."""

class SolveError(MotusError):
    """A task that cannot be solved as asked (its transcription or initial guess)."""

class ResultError(MotusError):
    """A result directory that cannot be read or written, or an export that fails."""

def builtin_models() -> List[str]:
    """Names of the built-in models."""

class Model:
    """A tree of Denavit-Hartenberg joints with rigid links, limits and named points.

    ``source``: a built-in model's name, a model file's path (TOML, JSON for .json) or a
    dict with the file's keys; ``stature`` (m) and ``body_mass`` (kg) scale it.
    Per-sample arguments are one sample, shape (dof,), or many, shape (n, dof); results
    take the same leading shape.
    """

    def __init__(
        self,
        source: Union[PathLike, Mapping[str, Any]],
        *,
        stature: Optional[float] = None,
        body_mass: Optional[float] = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def joints(self) -> List[Dict[str, Any]]: ...
    @property
    def q_lower(self) -> FloatArray: ...
    @property
    def q_upper(self) -> FloatArray: ...
    @property
    def velocity_limits(self) -> FloatArray: ...
    @property
    def tau_lower(self) -> FloatArray: ...
    @property
    def tau_upper(self) -> FloatArray: ...
    @property
    def q_natural(self) -> FloatArray: ...
    @property
    def point_names(self) -> List[str]: ...
    @property
    def points(self) -> Dict[str, Dict[str, Any]]: ...
    @property
    def total_mass(self) -> float: ...
    @property
    def gravity(self) -> FloatArray: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def forward_kinematics(self, q: ArrayLike) -> Tuple[FloatArray, FloatArray]:
        """World rotations (..., dof, 3, 3) and origins (..., dof, 3) of the joint frames."""
    def point_positions(
        self, q: ArrayLike, points: Optional[Sequence[str]] = None
    ) -> FloatArray:
        """World positions (..., len(points), 3) of named points (all by default)."""
    def point_jacobian(self, q: ArrayLike, point: str) -> FloatArray:
        """Translational Jacobian (..., 3, dof) of a named point."""
    def center_of_mass(self, q: ArrayLike) -> FloatArray:
        """World position (..., 3) of the whole-body centre of mass."""
    def inverse_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        qdd: ArrayLike,
        external: Optional[Sequence[Mapping[str, Any]]] = None,
    ) -> FloatArray:
        """Joint torques (..., dof), eq. (7); ``external``: dicts with link, point, force."""
    def forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        external: Optional[Sequence[Mapping[str, Any]]] = None,
    ) -> FloatArray:
        """Joint accelerations (..., dof), eq. (9)."""
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix (..., dof, dof)."""

class Task:
    """A validated task; keyword arguments set ``[method]`` keys in place of the file's.

    Method settings: formulation, discretization, intervals, control_points,
    shooting_substeps, max_iterations, time_limit, tolerance, hessian, linear_solver,
    solver, continuation, guess, obstacle_continuation (None leaves the file's value).
    """

    def __init__(self, source: Union[PathLike, Mapping[str, Any]], **method: Any) -> None: ...
    @staticmethod
    def from_toml(
        text: str, *, name: str = "<string>", base: PathLike = ".", **method: Any
    ) -> "Task": ...
    @staticmethod
    def from_dict(
        spec: Mapping[str, Any], *, name: str = "<dict>", base: PathLike = ".", **method: Any
    ) -> "Task": ...
    def with_method(self, **method: Any) -> "Task": ...
    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def file(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def model(self) -> Model: ...
    @property
    def formulation(self) -> str: ...
    @property
    def discretization(self) -> str: ...
    @property
    def intervals(self) -> int: ...
    @property
    def control_points(self) -> Optional[int]: ...

class Result:
    """What a solve produced: the content of a result directory, the motion as arrays."""

    @staticmethod
    def load(path: PathLike) -> "Result": ...
    def save(self, dir: PathLike) -> List[Path]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def export(
        self, path: PathLike, format: Optional[str] = None, *, fps: float = 60.0
    ) -> Path: ...
    def plot(self, dir: PathLike) -> List[Path]: ...
    def animate(self, path: PathLike) -> Path: ...
    @property
    def status(self) -> str: ...
    @property
    def success(self) -> bool: ...
    @property
    def message(self) -> str: ...
    @property
    def formulation(self) -> str: ...
    @property
    def discretization(self) -> str: ...
    @property
    def intervals(self) -> int: ...
    @property
    def control_points(self) -> Optional[int]: ...
    @property
    def final_time(self) -> float: ...
    @property
    def objective(self) -> float: ...
    @property
    def objective_terms(self) -> List[Dict[str, Any]]: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_seconds(self) -> float: ...
    @property
    def stages(self) -> List[Dict[str, Any]]: ...
    @property
    def sizes(self) -> Dict[str, int]: ...
    @property
    def constraint_violation(self) -> float: ...
    @property
    def task(self) -> str: ...
    @property
    def model(self) -> Model: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def time(self) -> FloatArray: ...
    @property
    def q(self) -> FloatArray: ...
    @property
    def qd(self) -> FloatArray: ...
    @property
    def qdd(self) -> FloatArray: ...
    @property
    def tau(self) -> FloatArray: ...
    @property
    def ground_reaction_forces(self) -> Optional[FloatArray]:
        """(samples, points, 3), N, world x, y, z per contact point; None without contacts."""
    @property
    def contact_points(self) -> List[str]: ...
    @property
    def contact_names(self) -> List[str]: ...
    @property
    def contact_forces(self) -> Optional[FloatArray]:
        """(samples, contacts, 3), N: each contact's force, the sum over its points; None without contacts."""
    @property
    def contact_centers_of_pressure(self) -> Optional[FloatArray]:
        """(samples, contacts, 2), m, world x, y; NaN where undefined; None without contacts."""
    @property
    def center_of_pressure(self) -> Optional[FloatArray]:
        """(samples, 2), m, world x, y, of all contacts; NaN where undefined; None without contacts."""
    @property
    def center_of_mass(self) -> Optional[FloatArray]:
        """(samples, 3), m; None for a massless model."""
    @property
    def center_of_mass_velocity(self) -> Optional[FloatArray]:
        """(samples, 3), m/s; None for a massless model."""
    @property
    def l5_s1_moment(self) -> Optional[FloatArray]:
        """(samples, 3), N m: the net moment about L5/S1 along the axes of `l5_s1_joints`; None without lumbar joints."""
    @property
    def l5_s1_joints(self) -> List[str]: ...

def load_result(path: PathLike) -> Result: ...
def solve(
    task: Union[Task, PathLike, Mapping[str, Any]],
    *,
    guess: Optional[Union[Result, PathLike]] = None,
    progress: Optional[Callable[[Dict[str, float]], Any]] = None,
    **method: Any,
) -> Result: ...
def solve_many(
    tasks: Sequence[Union[Task, PathLike, Mapping[str, Any]]],
    *,
    threads: Optional[int] = None,
    **method: Any,
) -> List[Result]: ...
