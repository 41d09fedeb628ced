"""
contourlab's C++ core: axis models, plants, exact path geometry and the fixed-rate simulation loop.
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AxisConfig', 'AxisPlantParams', 'Controller', 'CoreError', 'CrossCoupledController', 'DesignModel', 'DiscreteAxisModel', 'FeedforwardController', 'FootPoint', 'MAX_AXES', 'MachineModel', 'PController', 'Path', 'PlantOrder', 'RhcController', 'Segment', 'Simulation', 'SimulationStatus', 'build_info', 'discretise', 'integrate_plant', 'time_control']
class CoreError(ValueError):
    pass
class DesignModel:
    """
    First-order velocity loop tau v' + v = kv Vc the controller believes.
    """
    def __init__(self, tau: typing.SupportsFloat | typing.SupportsIndex, kv: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def kv(self) -> float:
        """
        gain, (mm/s)/V
        """
    @kv.setter
    def kv(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tau(self) -> float:
        """
        time constant, s
        """
    @tau.setter
    def tau(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class DiscreteAxisModel:
    """
    Exact ZOH discretisation: p+ = p + pv v + bp Vc, v+ = a v + bv Vc.
    """
    @property
    def a(self) -> float:
        ...
    @property
    def bp(self) -> float:
        ...
    @property
    def bv(self) -> float:
        ...
    @property
    def pv(self) -> float:
        ...
class PlantOrder:
    """
    Members:
    
      first
    
      second
    """
    __members__: typing.ClassVar[dict[str, PlantOrder]]
    first: typing.ClassVar[PlantOrder]
    second: typing.ClassVar[PlantOrder]
    @typing.overload
    def __eq__(self, other: PlantOrder) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PlantOrder) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class AxisPlantParams:
    """
    The simulated truth of one axis's velocity loop.
    """
    order: PlantOrder
    def __init__(self) -> None:
        ...
    @property
    def coulomb_v(self) -> float:
        """
        Coulomb friction, V
        """
    @coulomb_v.setter
    def coulomb_v(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def kv(self) -> float:
        """
        (mm/s)/V
        """
    @kv.setter
    def kv(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def load_sine_hz(self) -> float:
        """
        sinusoidal load frequency, Hz
        """
    @load_sine_hz.setter
    def load_sine_hz(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def load_sine_v(self) -> float:
        """
        sinusoidal load amplitude, V
        """
    @load_sine_v.setter
    def load_sine_v(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def load_step_time_s(self) -> float:
        """
        step load start, s
        """
    @load_step_time_s.setter
    def load_step_time_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def load_step_v(self) -> float:
        """
        step load, V
        """
    @load_step_v.setter
    def load_step_v(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tau(self) -> float:
        """
        s (first-order plant)
        """
    @tau.setter
    def tau(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def viscous_v_per_mm_s(self) -> float:
        """
        viscous friction, V/(mm/s)
        """
    @viscous_v_per_mm_s.setter
    def viscous_v_per_mm_s(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def wn(self) -> float:
        """
        rad/s
        """
    @wn.setter
    def wn(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def zeta(self) -> float:
        ...
    @zeta.setter
    def zeta(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class AxisConfig:
    """
    One servo axis of a machine.
    """
    design: DesignModel
    name: str
    plant: AxisPlantParams
    def __init__(self) -> None:
        ...
    @property
    def command_limit_v(self) -> float:
        ...
    @command_limit_v.setter
    def command_limit_v(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def encoder_resolution_mm(self) -> float:
        ...
    @encoder_resolution_mm.setter
    def encoder_resolution_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def kp(self) -> float:
        """
        position-loop gain, V/mm
        """
    @kp.setter
    def kp(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def noise_std_mm(self) -> float:
        ...
    @noise_std_mm.setter
    def noise_std_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def path_coordinate(self) -> int:
        """
        0 X, 1 Y, 2 Z, -1 none
        """
    @path_coordinate.setter
    def path_coordinate(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class MachineModel:
    """
    A machine as the simulation sees it.
    """
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        ...
    @property
    def axes(self) -> list[AxisConfig]:
        ...
    @axes.setter
    def axes(self, arg0: collections.abc.Sequence[AxisConfig]) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def substep(self) -> float:
        """
        longest RK4 sub-step, s
        """
    @substep.setter
    def substep(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def substeps(self) -> int:
        ...
    @property
    def ts(self) -> float:
        """
        control period, s
        """
    @ts.setter
    def ts(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class Segment:
    """
    One exact path segment, parametrised by arc length (mm).
    """
    @staticmethod
    def arc(start: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], end: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], center: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], normal_axis: typing.SupportsInt | typing.SupportsIndex, clockwise: bool, extra_turns: typing.SupportsInt | typing.SupportsIndex = 0) -> Segment:
        ...
    @staticmethod
    def line(start: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], end: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> Segment:
        ...
    def closest(self, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], s_hint: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> float:
        ...
    def point(self, s: typing.SupportsFloat | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    def tangent(self, s: typing.SupportsFloat | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def end(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def is_arc(self) -> bool:
        ...
    @property
    def length(self) -> float:
        """
        mm
        """
    @property
    def radius(self) -> float:
        """
        mm
        """
    @property
    def rise(self) -> float:
        """
        mm along the normal
        """
    @property
    def start(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def sweep(self) -> float:
        """
        signed swept angle, rad
        """
class FootPoint:
    """
    Nearest path point: segment, arc length in it (mm), point, distance (mm).
    """
    @property
    def distance(self) -> float:
        ...
    @property
    def point(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @property
    def s(self) -> float:
        ...
    @property
    def segment(self) -> int:
        ...
class Path:
    """
    The exact programmed path, one segment per program block.
    """
    @staticmethod
    def from_columns(motion: typing.Annotated[numpy.typing.ArrayLike, numpy.int8], start: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], end: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], center: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], normal_axis: typing.Annotated[numpy.typing.ArrayLike, numpy.int8], turns: typing.Annotated[numpy.typing.ArrayLike, numpy.int32]) -> Path:
        """
        Build from a Program's columns (motion kinds 0 G0, 1 G1, 2 G2, 3 G3, others stand still).
        """
    def __init__(self, segments: collections.abc.Sequence[Segment]) -> None:
        ...
    def __len__(self) -> int:
        ...
    def nearest(self, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], hint_segment: typing.SupportsInt | typing.SupportsIndex = 0, hint_s: typing.SupportsFloat | typing.SupportsIndex = 0.0, window_mm: typing.SupportsFloat | typing.SupportsIndex = 2.0) -> FootPoint:
        """
        Nearest path point to p, searched locally around the hint.
        """
    def points(self, segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32], s: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
        """
        Points (n, 3) at arc lengths s (mm) within the given segments.
        """
    def segment(self, index: typing.SupportsInt | typing.SupportsIndex) -> Segment:
        ...
    def tangents(self, segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32], s: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
        """
        Unit tangents (n, 3) at arc lengths s within the given segments.
        """
    def track(self, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], previous: FootPoint, reference_segment: typing.SupportsInt | typing.SupportsIndex, reference_arc: typing.SupportsFloat | typing.SupportsIndex, window_mm: typing.SupportsFloat | typing.SupportsIndex = 2.0) -> FootPoint:
        """
        Foot point of a moving point: nearest() from the previous foot, re-seeded from the reference.
        """
    @property
    def length(self) -> float:
        """
        total length, mm
        """
    @property
    def lengths(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        length of every segment, mm
        """
class Controller:
    """
    A contouring controller.
    """
    @property
    def horizon(self) -> int:
        ...
    @property
    def name(self) -> str:
        ...
class PController(Controller):
    """
    Independent-axis P control (no correction).
    """
    def __init__(self) -> None:
        ...
    def control(self: Controller, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tangent: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32] | None = None, arc: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, path: Path = None, foot: FootPoint | None = None) -> numpy.typing.NDArray[numpy.float64]:
        """
        One control step outside a simulation: the correction u(k).
        
        The controller must have been reset() for a machine with q axes. Stateful controllers (the
        integrators of ``ccc`` and of ``rhc`` with integral action) advance by one step.
        
        Parameters
        ----------
        position, velocity : (q,) float
            Measured axis positions (mm) and velocities (mm/s) at step k.
        reference, tangent : (rows, q) float
            Axis commands R(k), R(k+1), ... (mm) and unit path tangents there (zero where the
            machine stands); rows >= horizon + 1.
        segment, arc : (rows,) int and float, optional
            Path segment of each reference row and its arc length within the segment (mm); needed
            with ``path`` by the ``foot`` estimator.
        path : Path, optional
            The exact path.
        foot : FootPoint, optional
            Nearest path point of the measured position (``Path.nearest``), for the ``foot``
            estimator. Without ``path`` and ``foot`` the ``foot`` estimator falls back to
            ``reference``.
        
        Returns
        -------
        (q,) float
            u(k), V, added to the P loops' commands Vc = Kp (R - p) + u.
        """
    def reset(self: Controller, machine: MachineModel) -> None:
        """
        Prepare for a run on this machine (sizes, discretised design models, cleared integrators).
        """
class FeedforwardController(Controller):
    """
    P plus velocity feedforward (``pff``): u = v_ref / kv (V), v_ref = (R(k+1) - R(k)) / Ts (mm/s),
    kv the design model's gain ((mm/s)/V).
    """
    def __init__(self) -> None:
        ...
    def control(self: Controller, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tangent: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32] | None = None, arc: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, path: Path = None, foot: FootPoint | None = None) -> numpy.typing.NDArray[numpy.float64]:
        """
        One control step outside a simulation: the correction u(k).
        
        The controller must have been reset() for a machine with q axes. Stateful controllers (the
        integrators of ``ccc`` and of ``rhc`` with integral action) advance by one step.
        
        Parameters
        ----------
        position, velocity : (q,) float
            Measured axis positions (mm) and velocities (mm/s) at step k.
        reference, tangent : (rows, q) float
            Axis commands R(k), R(k+1), ... (mm) and unit path tangents there (zero where the
            machine stands); rows >= horizon + 1.
        segment, arc : (rows,) int and float, optional
            Path segment of each reference row and its arc length within the segment (mm); needed
            with ``path`` by the ``foot`` estimator.
        path : Path, optional
            The exact path.
        foot : FootPoint, optional
            Nearest path point of the measured position (``Path.nearest``), for the ``foot``
            estimator. Without ``path`` and ``foot`` the ``foot`` estimator falls back to
            ``reference``.
        
        Returns
        -------
        (q,) float
            u(k), V, added to the P loops' commands Vc = Kp (R - p) + u.
        """
    def reset(self: Controller, machine: MachineModel) -> None:
        """
        Prepare for a run on this machine (sizes, discretised design models, cleared integrators).
        """
class CrossCoupledController(Controller):
    """
    Koren's cross-coupled controller (``ccc``): u = Kc eps + Ki sum(eps Ts), V.
    
    eps = (I - t t^T)(R - P) is the contour-error vector estimated with the unit commanded
    velocity t (mm).
    
    Parameters
    ----------
    kc : float
        Proportional gain, V/mm (>= 0).
    ki : float
        Integral gain, V/(mm s) (>= 0).
    """
    def __init__(self, kc: typing.SupportsFloat | typing.SupportsIndex = 4.0, ki: typing.SupportsFloat | typing.SupportsIndex = 100.0) -> None:
        ...
    def control(self: Controller, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tangent: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32] | None = None, arc: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, path: Path = None, foot: FootPoint | None = None) -> numpy.typing.NDArray[numpy.float64]:
        """
        One control step outside a simulation: the correction u(k).
        
        The controller must have been reset() for a machine with q axes. Stateful controllers (the
        integrators of ``ccc`` and of ``rhc`` with integral action) advance by one step.
        
        Parameters
        ----------
        position, velocity : (q,) float
            Measured axis positions (mm) and velocities (mm/s) at step k.
        reference, tangent : (rows, q) float
            Axis commands R(k), R(k+1), ... (mm) and unit path tangents there (zero where the
            machine stands); rows >= horizon + 1.
        segment, arc : (rows,) int and float, optional
            Path segment of each reference row and its arc length within the segment (mm); needed
            with ``path`` by the ``foot`` estimator.
        path : Path, optional
            The exact path.
        foot : FootPoint, optional
            Nearest path point of the measured position (``Path.nearest``), for the ``foot``
            estimator. Without ``path`` and ``foot`` the ``foot`` estimator falls back to
            ``reference``.
        
        Returns
        -------
        (q,) float
            u(k), V, added to the P loops' commands Vc = Kp (R - p) + u.
        """
    def reset(self: Controller, machine: MachineModel) -> None:
        """
        Prepare for a run on this machine (sizes, discretised design models, cleared integrators).
        """
    @property
    def integrator(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        integrated contour error sum(eps Ts), mm s
        """
    @property
    def kc(self) -> float:
        """
        V/mm
        """
    @property
    def ki(self) -> float:
        """
        V/(mm s)
        """
class RhcController(Controller):
    """
    Receding-horizon LQ contouring controller (DESIGN.md section 5), q = 1..6 axes.
    
    Minimises eps(k+N)^T S eps(k+N) + sum_{i=k}^{k+N-1} [eps(i)^T Q eps(i) + u(i)^T R u(i)]
    over the first-order design models with the P loops closed, and applies u(k).
    
    Parameters
    ----------
    horizon : int
        N, control steps (>= 1).
    q, s : float
        Stage and terminal contour-error weights Q and S, 1/mm^2 (>= 0).
    r : float
        Control-effort weight R, 1/V^2 (> 0), on every axis.
    estimator : {"reference", "foot"}
        Contour-error linearisation: the reference point and its tangent (the paper's) or the
        foot point of the measured position, carried along the reference over the horizon.
    integral : float
        Weight W of the integrated contour error z (mm s), 1/(mm^2 s^2); 0 turns integral action off.
    r_axis : sequence of float, optional
        Per-axis R, 1/V^2 (overrides ``r``; one entry per machine axis).
    """
    def __init__(self, horizon: typing.SupportsInt | typing.SupportsIndex = 20, q: typing.SupportsFloat | typing.SupportsIndex = 1000.0, s: typing.SupportsFloat | typing.SupportsIndex = 1000.0, r: typing.SupportsFloat | typing.SupportsIndex = 1.0, estimator: str = 'foot', integral: typing.SupportsFloat | typing.SupportsIndex = 0.0, r_axis: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex] | None = None) -> None:
        ...
    def control(self: Controller, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tangent: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], segment: typing.Annotated[numpy.typing.ArrayLike, numpy.int32] | None = None, arc: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, path: Path = None, foot: FootPoint | None = None) -> numpy.typing.NDArray[numpy.float64]:
        """
        One control step outside a simulation: the correction u(k).
        
        The controller must have been reset() for a machine with q axes. Stateful controllers (the
        integrators of ``ccc`` and of ``rhc`` with integral action) advance by one step.
        
        Parameters
        ----------
        position, velocity : (q,) float
            Measured axis positions (mm) and velocities (mm/s) at step k.
        reference, tangent : (rows, q) float
            Axis commands R(k), R(k+1), ... (mm) and unit path tangents there (zero where the
            machine stands); rows >= horizon + 1.
        segment, arc : (rows,) int and float, optional
            Path segment of each reference row and its arc length within the segment (mm); needed
            with ``path`` by the ``foot`` estimator.
        path : Path, optional
            The exact path.
        foot : FootPoint, optional
            Nearest path point of the measured position (``Path.nearest``), for the ``foot``
            estimator. Without ``path`` and ``foot`` the ``foot`` estimator falls back to
            ``reference``.
        
        Returns
        -------
        (q,) float
            u(k), V, added to the P loops' commands Vc = Kp (R - p) + u.
        """
    def reset(self: Controller, machine: MachineModel) -> None:
        """
        Prepare for a run on this machine (sizes, discretised design models, cleared integrators).
        """
    @property
    def closed_loop_a(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        Abar = A - B Kp_sel (2q x 2q), states [p_1 v_1 ... p_q v_q] in mm and mm/s, after reset()
        """
    @property
    def estimator(self) -> str:
        ...
    @property
    def input_b(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        B (2q x q): mm/V and (mm/s)/V, after reset()
        """
    @property
    def integral(self) -> float:
        """
        integral weight W, 1/(mm^2 s^2)
        """
    @property
    def integrator(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        integrated contour error z the next step starts from, mm s
        """
    @property
    def kp(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        P gains, V/mm
        """
    @property
    def last_estimate(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        contour-error estimate at the last step, mm
        """
    @property
    def needs_foot(self) -> bool:
        ...
    @property
    def q(self) -> float:
        """
        stage weight Q, 1/mm^2
        """
    @property
    def r(self) -> float:
        """
        effort weight R, 1/V^2
        """
    @property
    def s(self) -> float:
        """
        terminal weight S, 1/mm^2
        """
    @property
    def states(self) -> int:
        """
        model states after reset(): 2q, or 3q with integral action
        """
class SimulationStatus:
    @property
    def diverged(self) -> bool:
        ...
    @property
    def reason(self) -> str:
        ...
    @property
    def step(self) -> int:
        ...
    @property
    def steps_done(self) -> int:
        ...
    @property
    def time_s(self) -> float:
        ...
class Simulation:
    """
    The fixed-rate simulation of a machine under a controller along a path.
    """
    def __init__(self, machine: MachineModel, path: Path, controller: Controller = None, fill: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] = ...) -> None:
        ...
    def reset(self, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[m, 1]"], first_segment: typing.SupportsInt | typing.SupportsIndex = 0, first_arc: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        """
        Put the axes at rest at position (mm) and restart time.
        """
    def run(self, reference: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]", "flags.c_contiguous"], tangent: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]", "flags.c_contiguous"], segment: typing.Annotated[numpy.typing.NDArray[numpy.int32], "[m, 1]"], arc: typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], n: typing.SupportsInt | typing.SupportsIndex) -> tuple[SimulationStatus, numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
        """
        Run n steps on a chunk of samples (n + horizon rows). Returns (status, position (n, q) mm,
        velocity (n, q) mm/s, command (n, q) V, contour_error (n,) mm); rows past status.steps_done are unset.
        """
    @property
    def divergence_bound_mm(self) -> float:
        ...
    @divergence_bound_mm.setter
    def divergence_bound_mm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def horizon(self) -> int:
        ...
    @property
    def steps_done(self) -> int:
        ...
    @property
    def time(self) -> float:
        """
        simulated time, s
        """
def build_info() -> dict:
    """
    How the core was compiled: dict of compiler, flags (the CMake build type's), simd (Eigen's
    instruction sets in use) and eigen (version).
    """
def discretise(model: DesignModel, ts: typing.SupportsFloat | typing.SupportsIndex) -> DiscreteAxisModel:
    """
    Exact zero-order-hold discretisation of a design model over ts seconds.
    """
def integrate_plant(params: AxisPlantParams, vc: typing.SupportsFloat | typing.SupportsIndex, duration: typing.SupportsFloat | typing.SupportsIndex, h: typing.SupportsFloat | typing.SupportsIndex, state: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"] = [0.0, 0.0, 0.0]) -> typing.Annotated[list[float], "FixedSize(3)"]:
    """
    Integrate one axis under a constant command vc (V) for duration s by RK4 steps of h s;
    returns the final (position mm, velocity mm/s, acceleration mm/s^2).
    """
def time_control(controller: Controller, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tangent: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], repeats: typing.SupportsInt | typing.SupportsIndex = 5) -> tuple:
    """
    Time a controller's step in C++, for the benchmarks.
    
    Runs ``compute()`` on K consecutive windows (window k: state row k, reference and tangent
    rows k .. k + horizon), ``repeats`` times over, with the GIL released; no Python in the timed
    loop. Without path information the ``foot`` estimator falls back to ``reference``.
    
    Parameters
    ----------
    controller : Controller
        Reset for a machine with q axes.
    position, velocity : (K, q) float
        Measured axis positions (mm) and velocities (mm/s) of each step.
    reference, tangent : (rows, q) float
        Axis commands (mm) and unit tangents, rows >= K + horizon.
    repeats : int
        Timed passes over the K steps.
    
    Returns
    -------
    seconds : (repeats,) float
        Mean wall time of one step in each pass, s.
    u : (K, q) float
        The corrections of the last pass, V.
    """
MAX_AXES: int = 6
__version__: str = '0.1.0'
