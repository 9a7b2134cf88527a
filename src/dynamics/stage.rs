//! The motorized rotary stages: each moves toward its setpoint as fast as its speed and
//! acceleration limits allow (a trapezoidal velocity profile), like a real stage.

use crate::Real;
use crate::config::StageParams;

/// Both stages' motion: angles (rad), angular speeds (rad/s), setpoints (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageDrive {
    /// Current angles `(phi_left, phi_right)` (rad).
    pub angle: [Real; 2],
    /// Current angular speeds (rad/s).
    pub speed: [Real; 2],
    /// Setpoints (rad).
    pub target: [Real; 2],
    /// Limits.
    pub limits: StageParams,
}

impl StageDrive {
    /// Stages at rest at `angle`, with that setpoint.
    pub fn at_rest(angle: [Real; 2], limits: StageParams) -> Self {
        Self {
            angle,
            speed: [0.0; 2],
            target: angle,
            limits,
        }
    }

    /// Whether both stages are at their setpoints and at rest.
    pub fn settled(&self) -> bool {
        (0..2).all(|i| self.angle[i] == self.target[i] && self.speed[i] == 0.0)
    }

    /// Advances both stages by `dt` (s) and returns the new angles.
    pub fn advance(&mut self, dt: Real) -> [Real; 2] {
        for i in 0..2 {
            let (x, v) = advance_axis(self.angle[i], self.speed[i], self.target[i], self.limits, dt);
            self.angle[i] = x;
            self.speed[i] = v;
        }
        self.angle
    }
}

/// One axis: the speed that still stops at the target under the acceleration limit,
/// capped by the speed limit, reached within the acceleration limit.
fn advance_axis(x: Real, v: Real, target: Real, lim: StageParams, dt: Real) -> (Real, Real) {
    let (vmax, amax) = (lim.max_speed, lim.max_acceleration);
    let d = target - x;
    // Close enough to stop this step: land exactly.
    if d.abs() <= vmax * dt
        && v.abs() <= amax * dt
        && (d.abs() <= 0.5 * amax * dt * dt || (d - v * dt).abs() <= 0.5 * amax * dt * dt)
    {
        return (target, 0.0);
    }
    // The speed u toward the target at the end of this step from which braking at amax
    // stops exactly at the target, counting the distance this step covers,
    // u² = 2 amax (|d| - (u0 + u) dt / 2).
    let u0 = v * d.signum();
    let disc = amax * amax * dt * dt + 8.0 * amax * d.abs() - 4.0 * amax * dt * u0;
    let brake = (0.5 * (disc.max(0.0).sqrt() - amax * dt)).max(0.0);
    let desired = d.signum() * brake.min(vmax);
    let dv = (desired - v).clamp(-amax * dt, amax * dt);
    let v_new = v + dv;
    let x_new = x + 0.5 * (v + v_new) * dt;
    // Never overshoot a target approached from one side.
    if (target - x_new) * d < 0.0 {
        return (target, 0.0);
    }
    (x_new, v_new)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: StageParams = StageParams {
        max_speed: 1.0,
        max_acceleration: 4.0,
    };

    #[test]
    fn reaches_the_setpoint_within_limits_and_stops() {
        let mut s = StageDrive::at_rest([0.0, 0.0], LIM);
        s.target = [2.0, -0.3];
        let dt = 1e-3;
        let mut last = s.speed;
        let mut t = 0.0;
        while !s.settled() && t < 10.0 {
            s.advance(dt);
            for i in 0..2 {
                assert!(s.speed[i].abs() <= LIM.max_speed + 1e-12);
                assert!(
                    (s.speed[i] - last[i]).abs() <= LIM.max_acceleration * dt + 1e-12,
                    "axis {i} t {t}: {last:?} -> {:?} at {:?}",
                    s.speed,
                    s.angle
                );
            }
            last = s.speed;
            t += dt;
        }
        assert!(s.settled(), "not settled after {t} s: {s:?}");
        // Time-optimal for 2 rad at 1 rad/s and 4 rad/s²: 2/1 + 1/4 = 2.25 s.
        assert!((t - 2.25).abs() < 0.02, "{t}");
    }

    #[test]
    fn follows_a_moving_setpoint() {
        let mut s = StageDrive::at_rest([0.0, 0.0], LIM);
        let dt = 1e-3;
        for k in 1..=3000 {
            let t = k as f64 * dt;
            s.target = [0.5 * t, 0.5 * t];
            s.advance(dt);
        }
        // Behind a ramp of 0.5 rad/s by about the acceleration lag v²/(2a) ... and catching up.
        assert!((s.angle[0] - 1.5).abs() < 0.05, "{s:?}");
        assert!((s.speed[0] - 0.5).abs() < 0.05, "{s:?}");
    }
}
