"""Weights, gains and contact limits of the whole-body controller (note section 10)."""

from __future__ import annotations

import dataclasses as dc

from drake_dcm.validation import ConfigError, check_positive, check_range


@dc.dataclass
class WbcConfig:
    """Inverse-dynamics QP settings.

    Weights multiply squared task errors in acceleration units: the linear
    momentum rate is divided by m (CoM acceleration, m/s^2) and the angular one
    by m rho^2 with rho the robot's `gyration_radius` (about the centroidal
    inertia, rad/s^2); the rest are in m/s^2 and rad/s^2, so the defaults
    suit robots of any mass. Gains are PD gains (1/s^2, 1/s) on pose errors. The
    posture task pulls every joint towards the nominal posture, with a much
    smaller weight on the leg joints (those between the pelvis and a foot),
    whose motion the feet, pelvis and momentum tasks already determine, except at a
    straight knee: there the leg's Jacobian loses the direction along the leg, and a
    swinging leg needs `w_posture_swing_leg` (its joints' weight while its foot swings; 0:
    `w_posture_legs`) to bend it again.
    Friction uses an inner pyramid of the cone of coefficient `mu`.

    The angular momentum (CMP) strategy (`drake_dcm.wbc.cmp`, off while `cmp_max_offset` is
    0): when the CMP of the desired linear momentum rate leaves the stance soles, the desired
    angular momentum rate puts the CoP on them (the CMP at most `cmp_max_offset` beyond), until
    the angular momentum reaches `cmp_max_momentum` or the torso's tilt `cmp_max_lean`; the
    damping that brings it back afterwards keeps the CoP on the soles. While the soles bound
    either, both momentum tasks' errors are multiplied by `cmp_momentum_gain` (their weights by
    its square), so that the torso, pelvis and posture tasks yield to them.
    """

    mu: float = 0.7
    min_normal_force: float = 0.0  # N per corner in contact
    max_normal_force: float = 1500.0  # N per corner
    w_linear_momentum: float = 100.0
    w_angular_momentum: float = 1.0
    angular_momentum_damping: float = 2.0  # 1/s: kdot_d = -k_d k
    cmp_max_offset: float = 0.0  # m: CMP beyond the support via angular momentum (0: off)
    cmp_max_momentum: float = 5.0  # N m s: the angular momentum that strategy may build up
    cmp_max_lean: float = 0.2  # rad: the torso tilt that strategy may build up
    cmp_momentum_gain: float = 1.0  # momentum tasks' error gain while the soles bound them
    w_swing_foot: float = 10.0
    swing_kp: float = 400.0
    swing_kd: float = 40.0
    stance_foot_damping: float = 20.0  # 1/s: stance foot acceleration = -d V
    w_pelvis: float = 10.0
    pelvis_kp: float = 200.0
    pelvis_kd: float = 30.0
    w_torso: float = 5.0
    torso_kp: float = 200.0
    torso_kd: float = 30.0
    w_posture: float = 0.1
    w_posture_legs: float = 1e-3
    w_posture_swing_leg: float = 0.0  # a swinging leg's joints (0: w_posture_legs)
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    w_vdot: float = 1e-4  # regularisation of all accelerations
    w_force: float = 1e-4  # regularisation of the (normalised) corner forces
    primal_tol: float = 1e-6  # DAQP primal feasibility tolerance
    max_iter: int = 1000  # DAQP active-set iterations
    force_failure: bool = False  # test only: every solve reports failure (exercises the fallback)

    def validate(self, name: str = "wbc") -> None:
        check_range(f"{name}.mu", self.mu, 0.0, 2.0, lo_open=True)
        check_range(f"{name}.min_normal_force", self.min_normal_force, 0.0, 100.0, unit="N")
        check_range(f"{name}.max_normal_force", self.max_normal_force, self.min_normal_force,
                    1e5, lo_open=True, unit="N")
        for field in dc.fields(self):
            if field.name.startswith(("w_", "swing_k", "pelvis_k", "torso_k", "posture_k")):
                check_range(f"{name}.{field.name}", getattr(self, field.name), 0.0, 1e6)
        check_range(f"{name}.angular_momentum_damping", self.angular_momentum_damping, 0.0, 100.0,
                    unit="1/s")
        check_range(f"{name}.cmp_max_offset", self.cmp_max_offset, 0.0, 0.2, unit="m")
        check_range(f"{name}.cmp_max_momentum", self.cmp_max_momentum, 0.0, 100.0, lo_open=True,
                    unit="N m s")
        check_range(f"{name}.cmp_max_lean", self.cmp_max_lean, 0.0, 1.0, lo_open=True,
                    unit="rad")
        check_range(f"{name}.cmp_momentum_gain", self.cmp_momentum_gain, 1.0, 100.0)
        check_range(f"{name}.stance_foot_damping", self.stance_foot_damping, 0.0, 1000.0,
                    unit="1/s")
        check_positive(f"{name}.w_vdot", self.w_vdot)
        check_positive(f"{name}.w_force", self.w_force)
        check_range(f"{name}.primal_tol", self.primal_tol, 1e-12, 1e-2)
        if int(self.max_iter) != self.max_iter or not 1 <= self.max_iter <= 100000:
            raise ConfigError(f"{name}.max_iter = {self.max_iter}: must be an integer in "
                              "[1, 100000]")
