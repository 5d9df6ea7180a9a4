"""Estimator: CoM, CoM velocity and DCM from the plant state (paper eq. 2)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_dcm.robot.plant import RobotModel
from drake_dcm.tracker import ReferenceTable


def com_state(robot: RobotModel, plant_context, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CoM position (m) and velocity (m/s) in W for plant state x = [q; v]."""
    plant = robot.plant
    plant.SetPositionsAndVelocities(plant_context, x)
    return (plant.CalcCenterOfMassPositionInWorld(plant_context),
            plant.CalcCenterOfMassTranslationalVelocityInWorld(plant_context))


def dcm_from_com(com: np.ndarray, com_vel: np.ndarray, omega: float) -> np.ndarray:
    """Time-varying DCM xi = x + xdot / omega(t) (eq. 2)."""
    return com + com_vel / omega


def dcm_rate(com_vel: np.ndarray, com_acc: np.ndarray, omega: float,
             omega_dot: float) -> np.ndarray:
    """xidot = xdot + xddot / omega - xdot omegadot / omega^2 (time derivative of eq. 2)."""
    return com_vel + com_acc / omega - com_vel * omega_dot / omega**2


def com_acceleration(robot: RobotModel, contact_results: ContactResults) -> np.ndarray:
    """CoM acceleration (m/s^2, W) from the measured contact forces: sum f / m + g.

    Like foot force sensors, this sees the ground reaction only, not a push.
    """
    plant = robot.plant
    world = plant.world_body().index()
    total = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if info.bodyB_index() != world:
            total += info.contact_force()  # the force on body B
        if info.bodyA_index() != world:
            total -= info.contact_force()
    return total / robot.mass + plant.gravity_field().gravity_vector()


class StateEstimator(LeafSystem):
    """Inputs "state" (plant state), "dcm_reference" (for omega(t)) and
    "contact_results" (the plant's, for the CoM acceleration).

    Outputs "com", "com_vel" and "dcm" (3 each, world frame), computed
    directly from the current state, and "dcm_rate" (m/s) from the measured
    contact forces; omega is the reference's omega(t). Each output is
    computed only when something evaluates it.
    """

    def __init__(self, robot: RobotModel, table_dt: float):
        super().__init__()
        self._robot = robot
        self._plant_context = robot.plant.CreateDefaultContext()
        self._table_dt = table_dt
        self._table_memo: list = []  # [(reference, table)]: a pure function of the input
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._reference = self.DeclareAbstractInputPort("dcm_reference", Value[object](None))
        self._contacts = self.DeclareAbstractInputPort("contact_results",
                                                       Value(ContactResults()))
        inputs = {self.input_port_ticket(self._state.get_index()),
                  self.input_port_ticket(self._reference.get_index()), self.time_ticket()}
        cache = self.DeclareCacheEntry(
            "com_state", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_all),
            prerequisites_of_calc=inputs)
        self._cache = cache
        for name, rows in (("com", slice(0, 3)), ("com_vel", slice(3, 6)),
                           ("dcm", slice(6, 9))):
            self.DeclareVectorOutputPort(
                name, 3, lambda context, out, rows=rows: out.SetFromVector(
                    cache.Eval(context)[rows]),
                prerequisites_of_calc={cache.ticket()})
        self.DeclareVectorOutputPort(
            "dcm_rate", 3, self._calc_rate,
            prerequisites_of_calc={cache.ticket(),
                                   self.input_port_ticket(self._contacts.get_index())})

    def omega(self, context) -> tuple[float, float]:
        """omega(t) (rad/s) and omegadot(t) (rad/s^2) of the reference."""
        table = ReferenceTable.memo(self._table_memo, self._reference.Eval(context),
                                    self._table_dt)
        k = table.index(context.get_time())
        return float(table.omega[k]), float(table.omega_dot[k])

    def _calc_all(self, context, value) -> None:
        com, com_vel = com_state(self._robot, self._plant_context, self._state.Eval(context))
        omega, omega_dot = self.omega(context)
        value.set_value(np.concatenate([com, com_vel, dcm_from_com(com, com_vel, omega),
                                        [omega, omega_dot]]))

    def _calc_rate(self, context, output) -> None:
        x = self._cache.Eval(context)
        acc = com_acceleration(self._robot, self._contacts.Eval(context))
        output.SetFromVector(dcm_rate(x[3:6], acc, x[9], x[10]))

