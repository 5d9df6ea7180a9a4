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
