"""PI DCM tracking law (note section 10; the paper's [11]) as pure math.

With the DCM error e = xi - xi_d, the commanded VRP

    r_vrp_cmd = xi - (xidot_d - k_p e - k_i integral(e)) / b,   b = omega - omegadot/omega

makes the DCM dynamics (eq. 3) xidot = b (xi - r_vrp_cmd) = xidot_d - k_p e - k_i int(e),
so the error obeys edot = -k_p e - k_i int(e): a second-order decay with
characteristic polynomial s^2 + k_p s + k_i. The desired linear momentum
rate follows from the CoM dynamics (section II.B):

    ldot_d = m (omega^2 - omegadot) (x - r_vrp_cmd).

World frame, 3-D (z included), SI units.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_dcm.validation import check_range
from drake_dcm.wbc.grid import grid_row, grid_times


@dc.dataclass
class TrackerConfig:
    """PI gains (1/s, 1/s^2) and the anti-windup bound on the integral (m s)."""

    kp: float = 3.0
    ki: float = 1.0
    integral_limit: float = 0.05

    def validate(self, name: str = "tracker") -> None:
        check_range(f"{name}.kp", self.kp, 0.0, 100.0, lo_open=True, unit="1/s")
        check_range(f"{name}.ki", self.ki, 0.0, 1000.0, unit="1/s^2")
        check_range(f"{name}.integral_limit", self.integral_limit, 0.0, 10.0, unit="m s")


@dc.dataclass(frozen=True)
class TrackerOutput:
    """Commanded VRP (m), desired momentum rate (N) and the DCM error (m)."""

    vrp_cmd: np.ndarray
    ldot_d: np.ndarray
    error: np.ndarray


def track(config: TrackerConfig, mass: float, com: np.ndarray, dcm: np.ndarray,
          dcm_d: np.ndarray, dcm_dot_d: np.ndarray, omega: float, omega_dot: float,
          integral: np.ndarray) -> TrackerOutput:
    """The PI law above; `integral` is the running integral of the DCM error (m s)."""
    b = omega - omega_dot / omega
    e = dcm - dcm_d
    vrp_cmd = dcm + (config.kp * e + config.ki * integral - dcm_dot_d) / b
    ldot_d = (mass * (omega**2 - omega_dot)) * (com - vrp_cmd)
    return TrackerOutput(vrp_cmd, ldot_d, e)


def integrate_error(config: TrackerConfig, integral: np.ndarray, error: np.ndarray,
                    dt: float) -> np.ndarray:
    """Forward-Euler update of the error integral, clamped to +-integral_limit per axis."""
    limit = config.integral_limit
    return np.minimum(np.maximum(integral + dt * error, -limit), limit)


@dc.dataclass(frozen=True)
class ReferenceTable:
    """A DCM reference sampled on a regular time grid, for O(1) lookups at the control rate.

    Rows k hold the reference at t0 + k dt: DCM (m), its rate (m/s), VRP (m),
    omega (rad/s) and omegadot (rad/s^2), as `DcmReference.sample` gives them
    (end values held outside the reference's time span).
    """

    t0: float
    dt: float
    dcm: np.ndarray  # (K, 3)
    dcm_dot: np.ndarray
    vrp: np.ndarray
    omega: np.ndarray  # (K,)
    omega_dot: np.ndarray

    @staticmethod
    def build(reference, t0: float, dt: float, n: int) -> ReferenceTable:
        """Sample a `drake_dcm.reference.DcmReference` at t0 + k dt (s), k = 0 .. n - 1
        (`grid_times`)."""
        times = grid_times(t0, dt, n)
        s = reference.sample_many(times)
        return ReferenceTable(float(times[0]), dt, s.dcm, s.dcm_dot, s.vrp, s.omega, s.omega_dot)

    def index(self, t: float) -> int | None:
        """The row at time t, or None if t is not on the grid or outside it."""
        return grid_row(self.t0, self.dt, len(self.omega), t)
