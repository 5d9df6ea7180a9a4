"""Estimator: CoM, CoM velocity and DCM from the plant state (paper eq. 2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_dcm.robot.plant import RobotModel
from drake_dcm.systems.plant_context import declare_plant_context


def com_state(robot: RobotModel, plant_context) -> tuple[np.ndarray, np.ndarray]:
    """CoM position (m) and velocity (m/s) in W at the state of `plant_context`."""
    plant = robot.plant
    com = plant.CalcCenterOfMassPositionInWorld(plant_context)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(plant_context, com).get_coeffs()
    return com, momentum[3:] / robot.mass


def dcm_from_com(com: np.ndarray, com_vel: np.ndarray, omega: float) -> np.ndarray:
    """Time-varying DCM xi = x + xdot / omega(t) (eq. 2)."""
    return com + com_vel / omega


def dcm_rate(com_vel: np.ndarray, com_acc: np.ndarray, omega: float,
             omega_dot: float) -> np.ndarray:
    """xidot = xdot + xddot / omega - xdot omegadot / omega^2 (time derivative of eq. 2)."""
    return com_vel + com_acc / omega - com_vel * omega_dot / omega**2


def measured_contact_force(robot: RobotModel, contact_results: ContactResults) -> np.ndarray:
    """Total contact force on the robot (N, W) from the plant's contact results.

    Like foot force sensors, this sees the ground reaction only, not a push.
    """
    world = robot.plant.world_body().index()
    total = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if info.bodyB_index() != world:
            total += info.contact_force()  # the force on body B
        if info.bodyA_index() != world:
            total -= info.contact_force()
    return total


class ComState(NamedTuple):
    """The estimator's cache entry: CoM position (m), velocity (m/s) and DCM (m), world
    frame, with the reference's omega (rad/s) and omegadot (rad/s^2) at that time."""

    com: np.ndarray
    com_vel: np.ndarray
    dcm: np.ndarray
    omega: float
    omega_dot: float


class StateEstimator(LeafSystem):
    """Inputs "state" (plant state), "dcm_reference" (for omega(t)) and
    "contact_results" (the plant's, for the CoM acceleration). The optional
    input "kinematics" (the WBC's `WbcKinematics` of the same state) saves
    computing the CoM here; unconnected, it comes from "state" (in a scratch
    plant context held in a cache entry). The optional
    input "contact_force" (3, N, W: e.g. the WBC's planned total contact
    force) replaces the measured one in the CoM acceleration: it has none of
    the touchdown-impact spikes of the compliant contact.

    Outputs "com", "com_vel" and "dcm" (3 each, world frame), computed
    directly from the current state, and "dcm_rate" (m/s) from the contact
    force, xddot = f / m + g; omega is the reference's omega(t). Each output
    is computed only when something evaluates it.
    """

    def __init__(self, robot: RobotModel, table_dt: float):
        super().__init__()
        self._robot = robot
        self._table_dt = table_dt
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._plant_context = declare_plant_context(self, robot.plant, self._state)
        self._reference = self.DeclareAbstractInputPort("dcm_reference", Value[object](None))
        self._contacts = self.DeclareAbstractInputPort("contact_results",
                                                       Value(ContactResults()))
        self._kinematics = self.DeclareAbstractInputPort("kinematics", Value[object](None))
        self._force = self.DeclareVectorInputPort("contact_force", 3)
        inputs = {self.input_port_ticket(port.get_index())
                  for port in (self._state, self._reference, self._kinematics)}
        inputs.add(self.time_ticket())
        cache = self.DeclareCacheEntry(
            "com_state", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_all),
            prerequisites_of_calc=inputs)
        self._cache = cache
        for name in ("com", "com_vel", "dcm"):
            self.DeclareVectorOutputPort(
                name, 3, lambda context, out, name=name: out.SetFromVector(
                    getattr(cache.Eval(context), name)),
                prerequisites_of_calc={cache.ticket()})
        self.DeclareVectorOutputPort(
            "dcm_rate", 3, self._calc_rate,
            prerequisites_of_calc={cache.ticket(),
                                   self.input_port_ticket(self._contacts.get_index()),
                                   self.input_port_ticket(self._force.get_index())})

    @property
    def robot(self) -> RobotModel:
        return self._robot

    def omega(self, context) -> tuple[float, float]:
        """omega(t) (rad/s) and omegadot(t) (rad/s^2) of the reference."""
        t = context.get_time()
        table, k = self._reference.Eval(context).table(self._table_dt, t)
        return float(table.omega[k]), float(table.omega_dot[k])

    def _calc_all(self, context, value) -> None:
        """The `ComState` at the current state and time."""
        if self._kinematics.HasValue(context):
            kin = self._kinematics.Eval(context)
            com, com_vel = kin.com, kin.com_vel
        else:
            com, com_vel = com_state(self._robot, self._plant_context.Eval(context))
        omega, omega_dot = self.omega(context)
        value.set_value(ComState(com, com_vel, dcm_from_com(com, com_vel, omega), omega, omega_dot))

    def _calc_rate(self, context, output) -> None:
        state = self._cache.Eval(context)
        if self._force.HasValue(context):
            force = self._force.Eval(context)
        else:
            force = measured_contact_force(self._robot, self._contacts.Eval(context))
        acc = force / self._robot.mass + self._robot.plant.gravity_field().gravity_vector()
        output.SetFromVector(dcm_rate(state.com_vel, acc, state.omega, state.omega_dot))

