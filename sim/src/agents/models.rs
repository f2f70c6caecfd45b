//! The behaviour models as pure functions: the intelligent driver model's acceleration
//! and the social force on a pedestrian.

use crate::geometry::Vec2;
use crate::scenario::{IdmConfig, SocialConfig};

/// What a driver sees ahead of it on its path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leader {
    /// Bumper-to-bumper gap, metres (may be ≤ 0 when already too close).
    pub gap: f64,
    /// The leader's speed along the driver's path, m/s.
    pub speed: f64,
}

/// Intelligent driver model acceleration (Treiber, Hennecke and Helbing 2000):
///
/// `a = a_max · [1 − (v / v0)^δ − (s*(v, Δv) / s)²]`, with the desired gap
/// `s* = s0 + max(0, v T + v Δv / (2 √(a_max b)))` and `Δv = v − v_leader`,
///
/// clamped to `[−max_deceleration, a_max]`. Without a leader the interaction term is 0.
/// A desired speed of (nearly) 0 brakes at `a_max` to a stand.
pub fn idm_acceleration(
    config: &IdmConfig,
    speed: f64,
    desired: f64,
    leader: Option<Leader>,
) -> f64 {
    let a_max = config.max_acceleration;
    let free = if desired > 1e-3 {
        1.0 - (speed.max(0.0) / desired).powf(config.exponent)
    } else if speed > 0.0 {
        -1.0
    } else {
        0.0
    };
    let interaction = match leader {
        Some(leader) => {
            let dv = speed - leader.speed;
            let braking = (a_max * config.comfortable_deceleration).sqrt();
            let desired_gap = config.min_gap
                + (speed * config.time_headway + speed * dv / (2.0 * braking)).max(0.0);
            let gap = leader.gap.max(0.01);
            (desired_gap / gap).powi(2)
        }
        None => 0.0,
    };
    (a_max * (free - interaction)).clamp(-config.max_deceleration, a_max)
}

/// A body a pedestrian keeps away from, at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// The point of its outline nearest the pedestrian's centre.
    pub nearest: Vec2,
    /// Distance from the pedestrian's centre to `nearest`, metres (0 inside).
    pub distance: f64,
}

/// Largest magnitude of the social force, m/s² (the exponential grows without bound
/// when bodies overlap).
pub const MAX_SOCIAL_FORCE: f64 = 20.0;

/// Social force on a pedestrian (Helbing and Molnár 1995), m/s²: the drive towards the
/// desired velocity, `(v0 ê − v) / τ`, plus for every neighbour a repulsion
/// `A · exp((r − d) / B) · n · w(φ)` away from its nearest point, where `r` is the
/// pedestrian's radius, `d` the distance from its centre to that point, `n` the unit
/// vector from the point to the centre, and `w(φ) = λ + (1 − λ)(1 + cos φ)/2` weighs
/// what is ahead (φ the angle between the walking direction and the neighbour) more than
/// what is behind. The total is clamped to [`MAX_SOCIAL_FORCE`].
pub fn social_force(
    config: &SocialConfig,
    position: Vec2,
    velocity: Vec2,
    radius: f64,
    desired_velocity: Vec2,
    neighbours: &[Neighbour],
) -> Vec2 {
    let tau = config.relaxation_time.max(1e-3);
    let mut force = [
        (desired_velocity[0] - velocity[0]) / tau,
        (desired_velocity[1] - velocity[1]) / tau,
    ];
    // Walking direction: the velocity, or the desired one when standing.
    let heading = unit(velocity).or_else(|| unit(desired_velocity));
    for neighbour in neighbours {
        let away = [
            position[0] - neighbour.nearest[0],
            position[1] - neighbour.nearest[1],
        ];
        let Some(n) = unit(away) else {
            continue;
        };
        let magnitude =
            config.strength * ((radius - neighbour.distance) / config.range.max(1e-3)).exp();
        let weight = match heading {
            Some(e) => {
                let cos_phi = -(n[0] * e[0] + n[1] * e[1]);
                config.anisotropy + (1.0 - config.anisotropy) * 0.5 * (1.0 + cos_phi)
            }
            None => 1.0,
        };
        force[0] += magnitude * weight * n[0];
        force[1] += magnitude * weight * n[1];
    }
    let norm = force[0].hypot(force[1]);
    if norm > MAX_SOCIAL_FORCE {
        let k = MAX_SOCIAL_FORCE / norm;
        force = [force[0] * k, force[1] * k];
    }
    force
}

/// `v / |v|`, or `None` for a (nearly) zero vector.
pub fn unit(v: Vec2) -> Option<Vec2> {
    let norm = v[0].hypot(v[1]);
    (norm > 1e-9).then(|| [v[0] / norm, v[1] / norm])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idm_free_road_closed_form() {
        let config = IdmConfig::default();
        // From rest: a_max. At the desired speed: 0. At half of it: a_max (1 − 2^−4).
        assert_eq!(idm_acceleration(&config, 0.0, 10.0, None), 1.5);
        assert_eq!(idm_acceleration(&config, 10.0, 10.0, None), 0.0);
        let half = idm_acceleration(&config, 5.0, 10.0, None);
        assert!((half - 1.5 * (1.0 - 0.0625)).abs() < 1e-12);
    }

    #[test]
    fn idm_equilibrium_gap_gives_zero_acceleration() {
        // Behind a leader at the same speed v, the acceleration is zero at the gap
        // s_e = (s0 + v T) / sqrt(1 − (v / v0)^δ).
        let config = IdmConfig::default();
        let (v, v0) = (8.0, 12.0);
        let s_e = (config.min_gap + v * config.time_headway) / (1.0 - (v / v0).powi(4)).sqrt();
        let a = idm_acceleration(&config, v, v0, Some(Leader { gap: s_e, speed: v }));
        assert!(a.abs() < 1e-12, "{a}");
        // Closer brakes, farther accelerates.
        assert!(
            idm_acceleration(
                &config,
                v,
                v0,
                Some(Leader {
                    gap: s_e * 0.9,
                    speed: v
                })
            ) < 0.0
        );
        assert!(
            idm_acceleration(
                &config,
                v,
                v0,
                Some(Leader {
                    gap: s_e * 1.1,
                    speed: v
                })
            ) > 0.0
        );
        // A standing obstacle at the minimum gap holds a standing car.
        let held = idm_acceleration(
            &config,
            0.0,
            v0,
            Some(Leader {
                gap: config.min_gap,
                speed: 0.0,
            }),
        );
        assert!(held.abs() < 1e-12, "{held}");
        // An obstacle right ahead brakes as hard as allowed.
        let hard = idm_acceleration(
            &config,
            14.0,
            v0,
            Some(Leader {
                gap: 1.0,
                speed: 0.0,
            }),
        );
        assert_eq!(hard, -config.max_deceleration);
    }

    #[test]
    fn social_force_relaxes_to_the_desired_velocity_and_repels() {
        let config = SocialConfig::default();
        let f = social_force(&config, [0.0, 0.0], [0.0, 0.0], 0.25, [1.0, 0.0], &[]);
        assert_eq!(f, [2.0, 0.0]);
        // A neighbour straight ahead at 1 m: repulsion A exp((0.25 − 1) / 0.3) backwards,
        // full weight (φ = 0).
        let n = Neighbour {
            nearest: [1.0, 0.0],
            distance: 1.0,
        };
        let f = social_force(&config, [0.0, 0.0], [1.0, 0.0], 0.25, [1.0, 0.0], &[n]);
        let expected = -7.0 * ((0.25f64 - 1.0) / 0.3).exp();
        assert!((f[0] - expected).abs() < 1e-12 && f[1] == 0.0, "{f:?}");
        // The same neighbour behind weighs λ = 0.5.
        let n = Neighbour {
            nearest: [-1.0, 0.0],
            distance: 1.0,
        };
        let f = social_force(&config, [0.0, 0.0], [1.0, 0.0], 0.25, [1.0, 0.0], &[n]);
        assert!((f[0] - 0.5 * -expected).abs() < 1e-12, "{f:?}");
    }
}
