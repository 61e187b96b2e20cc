"""Type stubs of the compiled core `pm_axis._core` (checked with mypy.stubtest)."""

from collections.abc import Sequence
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import disjoint_base

__all__ = [
    "__version__",
    "Plant",
    "check_plant",
    "check_sensors",
    "scalar_law",
    "pressure_feedback_law",
    "AxisController",
    "simulate",
    "check_controller",
    "Nmpc",
    "desired_pressures",
    "defaults",
    "sample_moves",
    "lukes_solve",
    "PolynomialLaw",
]

__version__: str

@final
class Plant:
    def __new__(cls, config: dict[str, Any]) -> Plant: ...
    @property
    def state(self) -> NDArray[np.float64]: ...
    @property
    def time(self) -> float: ...
    @property
    def end_stop_hit(self) -> bool: ...
    @property
    def motion(self) -> str: ...
    def mass_flows(self) -> NDArray[np.float64]: ...
    def muscle_forces(self) -> NDArray[np.float64]: ...
    def set_state(self, state: NDArray[np.float64]) -> None: ...
    def set_time(self, t: float) -> None: ...
    def clear_end_stop(self) -> None: ...
    def release(self) -> None: ...
    def hold(self, x: float) -> None: ...
    def prescribe(self, t: NDArray[np.float64], x: NDArray[np.float64], v: NDArray[np.float64]) -> None: ...
    def step(self, s_l: float, s_r: float, dt: float) -> None: ...
    def simulate(self, commands: NDArray[np.float64], dt: float) -> NDArray[np.float64]: ...

def check_plant(config: dict[str, Any]) -> None: ...
def defaults() -> dict[str, Any]: ...
def sample_moves(
    x0: float,
    p_mean0: float,
    channels: NDArray[np.int64],
    starts: NDArray[np.float64],
    durations: NDArray[np.float64],
    targets: NDArray[np.float64],
    t: NDArray[np.float64],
) -> NDArray[np.float64]: ...
def check_sensors(config: dict[str, Any]) -> None: ...
def scalar_law(
    f: Sequence[float] | NDArray[np.float64], g: Sequence[float] | NDArray[np.float64], q: float, r: float, degree: int
) -> NDArray[np.float64]: ...
def pressure_feedback_law(
    p: NDArray[np.float64],
    x_s: NDArray[np.float64],
    v_s: float,
    side: str = "left",
    lukes_degree: int = 3,
    pressure_bandwidth: float = 80.0,
    pressure_weights: tuple[float, float] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def check_controller(controller: dict[str, Any]) -> None: ...
def simulate(
    scenario: dict[str, Any],
    x: NDArray[np.float64],
    v: NDArray[np.float64],
    a: NDArray[np.float64],
    p_mean: NDArray[np.float64],
) -> dict[str, Any]: ...

@disjoint_base
class AxisController:
    def __new__(
        cls,
        scenario: dict[str, Any],
        x: NDArray[np.float64],
        v: NDArray[np.float64],
        a: NDArray[np.float64],
        p_mean: NDArray[np.float64],
    ) -> AxisController: ...
    def reset(self, measurement: Sequence[float] | NDArray[np.float64]) -> None: ...
    def step(self, t: float, measurement: Sequence[float] | NDArray[np.float64]) -> tuple[float, float]: ...
    def start_state(self) -> NDArray[np.float64]: ...
    def diagnostics(self) -> dict[str, Any]: ...
    @property
    def inner_sample_time(self) -> float: ...
    @property
    def sample_time(self) -> float: ...
    @property
    def next_time(self) -> float: ...

@final
class Nmpc:
    def __new__(
        cls,
        *,
        horizon: int = 15,
        sample_time: float = 5e-3,
        discretisation: str = "euler",
        iterations: int = 1,
        mu_relative: float = 1e-9,
        armijo: bool = True,
        pressure_limits: Sequence[float] = ...,
        constraint_penalty: float | bool | None = None,
        intermediate_points: list[int] = ...,
        mean_pressure_weight: float = 0.0,
        initialisation: str = "shift",
        model_mass: float = 30.0,
        mu_min: float = 1e-30,
    ) -> Nmpc: ...
    @property
    def horizon(self) -> int: ...
    @property
    def rows(self) -> int: ...
    @property
    def error_points(self) -> int: ...
    @property
    def u(self) -> NDArray[np.float64]: ...
    def config(self) -> dict[str, Any]: ...
    def predict(self, x0: ArrayLike, u: ArrayLike, f_hat: float = 0.0) -> NDArray[np.float64]: ...
    def jacobian(self, x0: ArrayLike, u: ArrayLike, f_hat: float = 0.0) -> NDArray[np.float64]: ...
    def reset(self, u: ArrayLike) -> None: ...
    def step(
        self,
        x0: ArrayLike,
        x_target: ArrayLike,
        u_append: ArrayLike,
        f_hat: float = 0.0,
        u_init: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float64], dict[str, Any]]: ...
    def benchmark_step(
        self,
        x0: ArrayLike,
        x_target: ArrayLike,
        u_append: ArrayLike,
        f_hat: float = 0.0,
        u_init: ArrayLike | None = None,
        repeats: int = 10_000,
    ) -> float: ...

def desired_pressures(
    x: ArrayLike, a: ArrayLike, p_mean: ArrayLike, f_hat: ArrayLike | None = None, model_mass: float = 30.0
) -> NDArray[np.float64]: ...
def lukes_solve(
    f: list[list[tuple[tuple[int, ...], float]]],
    g: list[list[list[tuple[tuple[int, ...], float]]]],
    q_matrix: list[list[float]] | None,
    q_poly: list[tuple[tuple[int, ...], float]] | None,
    r: list[list[float]],
    degree: int,
) -> PolynomialLaw: ...

@final
class PolynomialLaw:
    def __call__(self, x: ArrayLike) -> NDArray[np.float64]: ...
    def value(self, x: ArrayLike) -> Any: ...
    def gradient(self, x: ArrayLike) -> NDArray[np.float64]: ...
    def hjb_residual(self, x: ArrayLike) -> Any: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_inputs(self) -> int: ...
    @property
    def degree(self) -> int: ...
    @property
    def gain(self) -> NDArray[np.float64]: ...
    @property
    def riccati(self) -> NDArray[np.float64]: ...
    @property
    def exponents(self) -> NDArray[np.int64]: ...
    @property
    def coefficients(self) -> NDArray[np.float64]: ...
    @property
    def value_exponents(self) -> NDArray[np.int64]: ...
    @property
    def value_coefficients(self) -> NDArray[np.float64]: ...
