"""Estimator: CoM, CoM velocity and DCM from the plant state (paper eq. 2)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_dcm.robot.plant import RobotModel
from drake_dcm.tracker import ReferenceTable


def com_state(robot: RobotModel, plant_context, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CoM position (m) and velocity (m/s) in W for plant state x = [q; v]."""
    plant = robot.plant
    plant.SetPositionsAndVelocities(plant_context, x)
    com = plant.CalcCenterOfMassPositionInWorld(plant_context)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(plant_context, com)
    return com, momentum.translational() / robot.mass


def dcm_from_com(com: np.ndarray, com_vel: np.ndarray, omega: float) -> np.ndarray:
    """Time-varying DCM xi = x + xdot / omega(t) (eq. 2)."""
    return com + com_vel / omega


class StateEstimator(LeafSystem):
    """Inputs "state" (plant state) and "dcm_reference" (for omega(t)).

    Outputs "com", "com_vel" and "dcm" (3 each, world frame), computed
    directly from the current state; omega is the reference's omega(t).
    """

    def __init__(self, robot: RobotModel, table_dt: float):
        super().__init__()
        self._robot = robot
        self._plant_context = robot.plant.CreateDefaultContext()
        self._table_dt = table_dt
        self._table_memo: list = []  # [(reference, table)]: a pure function of the input
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._reference = self.DeclareAbstractInputPort("dcm_reference", Value[object](None))
        cache = self.DeclareCacheEntry(
            "com_state", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_all),
            prerequisites_of_calc={self.all_input_ports_ticket(), self.time_ticket()})
        self._cache = cache
        for name, rows in (("com", slice(0, 3)), ("com_vel", slice(3, 6)),
                           ("dcm", slice(6, 9))):
            self.DeclareVectorOutputPort(
                name, 3, lambda context, out, rows=rows: out.SetFromVector(
                    cache.Eval(context)[rows]),
                prerequisites_of_calc={cache.ticket()})

    def omega(self, context) -> float:
        table = ReferenceTable.memo(self._table_memo, self._reference.Eval(context),
                                    self._table_dt)
        return float(table.omega[table.index(context.get_time())])

    def _calc_all(self, context, value) -> None:
        com, com_vel = com_state(self._robot, self._plant_context, self._state.Eval(context))
        value.set_value(np.concatenate([com, com_vel, dcm_from_com(com, com_vel,
                                                                   self.omega(context))]))

