"""The three control schemes of Sec. VI-B as strategies behind one interface.

A scheme is chosen once, from its name (:func:`make_scheme`), and owns everything in which
the schemes differ; the pendulum layer, the whole-body controller and the nodes call it and
never ask which one they have:

=============================  ==============  ==========================  ===========  =====
scheme                         ZMP model       the IS-MPC is given         CoM restart  (40)
=============================  ==============  ==========================  ===========  =====
``closed-loop``                (19): λ, δ_d    measured c, ċ, z            measured     yes
``dcm-closed-loop-stabilizer`` x_z = x_z,r     measured c, ċ; model's z    measured     no
``open-loop-stabilizer``       x_z = x_z,r     the model's own c, ċ, z     model        no
=============================  ==============  ==========================  ===========  =====

- *ZMP model*: what the IS-MPC (24)-(38) plans with (:attr:`Scheme.zmp_model`).
- *Given*: its initial state at an update (:meth:`Scheme.mpc_state`); "the model" is the
  previous solved update's prediction at this update, its ``next_state``. Before the
  first update every scheme is given the measured state.
- *CoM restart*: where the whole-body controller's CoM/ZMP reference restarts after a
  solved update (:meth:`Scheme.restart_state`): the state the IS-MPC was given (the DCM
  stabilizer keeps the reference's own ZMP, see :class:`DcmClosedLoopStabilizer`).
- *(40)*: whether a known external force reaches the IS-MPC (:meth:`Scheme.known_force`).
- *Every δ* (:meth:`Scheme.command`): the closed loop holds the IS-MPC's reference between
  updates; the baselines correct it with the DCM stabilizer of
  :mod:`~closedloop_walking.core.stabilizer`, x_z^* = x_z,r + PID(x_u − x_u,r), clamped
  into the support polygon (Fig. 3(a)).

Positions [m], velocities [m/s], times [s]; all in the world frame, columns x, y.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from closedloop_walking.core.footsteps import FootstepPlan, SoleContact
from closedloop_walking.core.ismpc import ExternalForce, MpcSolution, MpcState
from closedloop_walking.core.stabilizer import DcmStabilizer
from closedloop_walking.core.support_polygon import project_onto_polygon, support_polygon
from closedloop_walking.core.zmp_dynamics import ZmpModel


@dataclass(frozen=True)
class PendulumMeasurement:
    """Measured pendulum state at ``t_s`` [s]: CoM [m], CoM velocity [m/s], ZMP [m], and the
    soles on the ground (SoleContact; the humanoid's whole-body controller, none for the
    pendulum plant)."""

    t_s: float
    com_xy_m: np.ndarray
    com_velocity_xy_mps: np.ndarray
    zmp_xy_m: np.ndarray
    contacts: tuple[SoleContact, ...] = ()


@dataclass(frozen=True)
class UpdateReference:
    """What the stabilizer tracks until the next update: the update's time t⁰ [s], its
    ZMP reference x_z,r [m] over [t⁰, t⁰ + Δt] and the modelled DCM x_u(t⁰) [m] (the
    baselines' model has no delay, so its first sample is at t⁰)."""

    t_s: float
    zmp_reference_xy_m: np.ndarray
    dcm_xy_m: np.ndarray

    @classmethod
    def of(cls, solution: MpcSolution) -> UpdateReference:
        return cls(solution.t_s, solution.zmp_reference_xy_m, solution.dcm_xy_m[0])


class Scheme(ABC):
    """One scheme of Sec. VI-B for a robot (a RobotConfig), stepped every ``period_s``."""

    name: ClassVar[str]

    def __init__(self, robot, period_s: float):
        self.robot = robot
        self.period_s = period_s
        self.zmp_model = self._zmp_model()

    @abstractmethod
    def _zmp_model(self) -> ZmpModel:
        """The ZMP model of the scheme's IS-MPC."""

    @abstractmethod
    def mpc_state(
        self, m: PendulumMeasurement, command_xy_m: np.ndarray, model_state: np.ndarray | None
    ) -> MpcState:
        """The IS-MPC's initial state at ``m.t_s``, with the ZMP command in force x_z^*;
        ``model_state``: the previous solved update's modelled (c, ċ, z) now, rows (3, 2),
        None before the first."""

    def restart_state(self, given: MpcState, reference: np.ndarray) -> np.ndarray:
        """(c, ċ, z) (3, 2) from which the whole-body CoM reference restarts after a solved
        update: the state the IS-MPC was ``given``; ``reference`` is the whole-body
        reference's own (c, ċ, z) at that tick."""
        return np.stack([given.com_xy_m, given.com_velocity_xy_mps, given.zmp_xy_m])

    def known_force(self, force: ExternalForce | None) -> ExternalForce | None:
        """The known external force the IS-MPC plans with (40); the baselines ignore it."""
        return None

    @abstractmethod
    def command_after_update(
        self, zmp_reference_xy_m: np.ndarray, command_xy_m: np.ndarray
    ) -> np.ndarray:
        """The ZMP command once an update is solved with the reference x_z,r^0 [m], from the
        command in force (before :meth:`command` of the tick)."""

    @abstractmethod
    def command(
        self,
        m: PendulumMeasurement,
        update: UpdateReference,
        plan: FootstepPlan,
        command_xy_m: np.ndarray,
    ) -> np.ndarray:
        """The ZMP command x_z^* [m] sent for the δ from ``m.t_s``, given the last solved
        update and the plan being executed (its contacts at ``m.t_s``)."""


class ClosedLoop(Scheme):
    """The closed-loop IS-MPC (Sec. III): the delayed first-order ZMP model (19) on the
    measured state, known forces (40), its reference sent unchanged (no stabilizer)."""

    name = "closed-loop"

    def _zmp_model(self) -> ZmpModel:
        z = self.robot.zmp_model
        return ZmpModel(z.lambda_per_s, z.delay_s)

    def mpc_state(self, m, command_xy_m, model_state) -> MpcState:
        return MpcState(
            m.t_s, m.com_xy_m, m.com_velocity_xy_mps, m.zmp_xy_m, command_xy_m, m.contacts
        )

    def known_force(self, force: ExternalForce | None) -> ExternalForce | None:
        return force

    def command_after_update(self, zmp_reference_xy_m, command_xy_m) -> np.ndarray:
        return zmp_reference_xy_m

    def command(self, m, update, plan, command_xy_m) -> np.ndarray:
        return command_xy_m


class _Stabilized(Scheme):
    """A baseline: the IS-MPC with the instantaneous ZMP (x_z = x_z,r) and the DCM
    stabilizer on its reference every δ."""

    def __init__(self, robot, period_s: float):
        super().__init__(robot, period_s)
        self.stabilizer = DcmStabilizer(robot.stabilizer, period_s)

    def _zmp_model(self) -> ZmpModel:
        return ZmpModel.instantaneous()

    def command_after_update(self, zmp_reference_xy_m, command_xy_m) -> np.ndarray:
        return command_xy_m  # the stabilizer corrects the new reference at this tick

    def command(self, m, update, plan, command_xy_m) -> np.ndarray:
        """x_z^* = x_z,r + PID(x_u − x_u,r), with x_u,r the model's DCM now: (3) with the ZMP
        held at its reference, x_u,r(t) = x_z,r + (x_u(t⁰) − x_z,r) e^{ω(t − t⁰)}; past Δt
        (a failed update) the reference is held at the end of its interval."""
        elapsed = min(m.t_s - update.t_s, self.robot.mpc.dt_s)
        zmp_reference = update.zmp_reference_xy_m
        omega = self.robot.omega_per_s
        dcm_reference = zmp_reference + (update.dcm_xy_m - zmp_reference) * np.exp(omega * elapsed)
        dcm_measured = m.com_xy_m + m.com_velocity_xy_mps / omega
        feet = self.robot.feet
        polygon = support_polygon(
            [c.pose for c in plan.contacts_at(m.t_s)], feet.sole_length_m, feet.sole_width_m
        )
        return self.stabilizer.update(
            dcm_measured, dcm_reference, zmp_reference, lambda p: project_onto_polygon(p, polygon)
        )


class DcmClosedLoopStabilizer(_Stabilized):
    """The semi-closed loop: the IS-MPC is given the measured CoM and CoM velocity (the
    measured DCM) with its model's ZMP. The whole-body CoM reference restarts from the
    measured CoM and velocity and keeps its own ZMP (the stabilized command it integrates),
    not the model's unstabilized reference."""

    name = "dcm-closed-loop-stabilizer"

    def mpc_state(self, m, command_xy_m, model_state) -> MpcState:
        zmp = m.zmp_xy_m if model_state is None else model_state[2]
        return MpcState(m.t_s, m.com_xy_m, m.com_velocity_xy_mps, zmp, command_xy_m, m.contacts)

    def restart_state(self, given: MpcState, reference: np.ndarray) -> np.ndarray:
        return np.stack([given.com_xy_m, given.com_velocity_xy_mps, reference[2]])


class OpenLoopStabilizer(_Stabilized):
    """The pattern generator: the IS-MPC runs on its own prediction (measured only at the
    first update), and the whole-body CoM reference restarts from that same state, the
    previous update's prediction."""

    name = "open-loop-stabilizer"

    def mpc_state(self, m, command_xy_m, model_state) -> MpcState:
        if model_state is None:
            com, velocity, zmp = m.com_xy_m, m.com_velocity_xy_mps, m.zmp_xy_m
        else:
            com, velocity, zmp = model_state
        return MpcState(m.t_s, com, velocity, zmp, command_xy_m, m.contacts)


_REGISTRY: dict[str, type[Scheme]] = {
    cls.name: cls for cls in (ClosedLoop, DcmClosedLoopStabilizer, OpenLoopStabilizer)
}
SCHEMES: tuple[str, ...] = tuple(_REGISTRY)
"""The scheme names, the closed loop first."""
STABILIZED_SCHEMES: tuple[str, ...] = tuple(
    name for name, cls in _REGISTRY.items() if issubclass(cls, _Stabilized)
)
"""The schemes that run a stabilizer (the two baselines of Sec. VI-B)."""


def make_scheme(name: str, robot, period_s: float) -> Scheme:
    """The scheme called ``name`` (one of :data:`SCHEMES`) for ``robot``, stepped every
    ``period_s`` [s]; ValueError naming the choices otherwise."""
    try:
        cls = _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scheme {name!r}; expected one of {SCHEMES}") from None
    return cls(robot, period_s)
