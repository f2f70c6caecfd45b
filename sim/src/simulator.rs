//! The simulation loop: advances the world and produces one [`Frame`] per scan.
//!
//! Frame `k` has its first beam at `k / scan_rate`; frames come while that time is before
//! the end of the duration. Before frame `k` the physics runs every step up to its stamp,
//! and the contacts that started in those steps (since the previous frame) go into the
//! frame's truth. Nothing is kept from one frame to the next but the physics state and the
//! random streams, so memory does not grow with the duration.

use crate::Frame;
use crate::geometry::Pose2;
use crate::geometry::Vec2;
use crate::scenario::{Issue, Scenario, ValidationErrors, validate};
use crate::sensor::lms200::rotate;
use crate::sensor::{Lms200, ScanPattern};
use crate::truth::{Class, Collision};
use crate::world::{Physics, Scene};

/// Overrides of a scenario's own settings, from the command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimOptions {
    /// Replaces the scenario's seed.
    pub seed: Option<u64>,
    /// Replaces the scenario's duration, seconds.
    pub duration: Option<f64>,
}

/// Why a simulation could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario did not validate.
    #[error(transparent)]
    Invalid(#[from] crate::scenario::ValidationErrors),
}

/// Produces the frames of a scenario, one per scan, in order.
pub struct Simulator {
    scenario: Scenario,
    scene: Scene,
    physics: Physics,
    sensor: Lms200,
    scan_count: u64,
    next: u64,
    collisions: Vec<Collision>,
}

/// One problem as a [`SimError`].
fn invalid(name: &str, path: &str, message: String) -> SimError {
    SimError::Invalid(ValidationErrors {
        name: name.to_string(),
        issues: vec![Issue {
            path: path.to_string(),
            message,
            line: None,
        }],
    })
}

/// Number of scans whose first beam is before `duration`, at `rate` scans per second.
fn scans_in(duration: f64, rate: f64) -> u64 {
    let scans = duration * rate;
    if !(scans.is_finite() && scans > 0.0) {
        return 0;
    }
    let whole = scans.round();
    if (scans - whole).abs() < 1e-9 {
        whole as u64
    } else {
        scans.ceil() as u64
    }
}

impl Simulator {
    /// Validates the scenario, applies the options and builds its world.
    pub fn new(scenario: &Scenario, options: &SimOptions) -> Result<Simulator, SimError> {
        let mut scenario = scenario.clone();
        if let Some(seed) = options.seed {
            scenario.seed = seed;
        }
        if let Some(duration) = options.duration {
            scenario.duration = duration;
        }
        let name = scenario.name.clone();
        validate(&scenario, &name)?;
        if !(scenario.duration.is_finite() && scenario.duration > 0.0) {
            return Err(invalid(
                &name,
                "duration",
                format!("{} must be positive and finite", scenario.duration),
            ));
        }
        let rate = scenario.physics.rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(invalid(
                &name,
                "physics.rate_hz",
                format!("{rate} must be positive and finite"),
            ));
        }
        let sensor = Lms200::new(
            &scenario.sensor,
            scenario.seed,
            scenario.truth.moving_speed_threshold,
        )
        .map_err(|e| {
            let text = e.to_string();
            let (path, message) = text.split_once(": ").unwrap_or(("sensor", text.as_str()));
            invalid(&name, path, message.to_string())
        })?;
        let scene = Scene::new(&scenario).map_err(|e| invalid(&name, &e.path, e.message))?;
        let physics = Physics::new(&scenario, &scene, rate);
        let scan_count = scans_in(scenario.duration, sensor.pattern().scan_rate_hz);
        Ok(Simulator {
            scenario,
            scene,
            physics,
            sensor,
            scan_count,
            next: 0,
            collisions: Vec::new(),
        })
    }

    /// The next frame, or `None` after the last scan of the duration.
    pub fn next_frame(&mut self) -> Option<Frame> {
        if self.next >= self.scan_count {
            return None;
        }
        let stamp = self.next as f64 / self.sensor.pattern().scan_rate_hz;
        self.collisions.clear();
        // The behaviours must be known over the whole sweep, a step beyond its last beam.
        let sweep = self
            .sensor
            .pattern()
            .time_offsets
            .iter()
            .copied()
            .fold(0.0, f64::max);
        self.scene.advance_behaviours(stamp + sweep);
        self.physics
            .advance_to(&self.scene, stamp, &mut self.collisions);
        let mut frame = self.sensor.scan(&self.scene, self.next, stamp);
        frame.truth.collisions = std::mem::take(&mut self.collisions);
        self.next += 1;
        Some(frame)
    }

    /// Number of frames produced so far (the index of the next one).
    pub fn next_index(&self) -> u64 {
        self.next
    }

    /// Number of frames the whole duration gives.
    pub fn scan_count(&self) -> u64 {
        self.scan_count
    }

    /// Scans per second.
    pub fn scan_rate_hz(&self) -> f64 {
        self.sensor.pattern().scan_rate_hz
    }

    /// The seed in use (the scenario's, or the override).
    pub fn seed(&self) -> u64 {
        self.scenario.seed
    }

    /// Beams per scan.
    pub fn beam_count(&self) -> usize {
        self.sensor.pattern().beam_count()
    }

    /// The beam geometry and timing.
    pub fn sensor(&self) -> &ScanPattern {
        self.sensor.pattern()
    }

    /// The scenario, with the options applied.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scene the sensor looks at.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Outlines of everything that never moves (buildings, furniture, parked vehicles),
    /// for display: class, instance id, world-frame polygon (discs as 16-gons), by id.
    pub fn static_outlines(&self) -> Vec<(Class, u32, Vec<Vec2>)> {
        self.scene.static_outlines()
    }

    /// Casts the nominal beams from `world_from_sensor` against the static scene only
    /// (buildings and furniture; no agents, no noise, no timing): the "raw ray casting"
    /// baseline. `out` receives one distance per beam, `+inf` where nothing is within the
    /// largest range.
    pub fn raycast_static(&self, world_from_sensor: Pose2, out: &mut Vec<f32>) {
        out.clear();
        let origin = world_from_sensor.translation();
        let max_range = self.sensor.range_model().max_range;
        let rotation = world_from_sensor.yaw.sin_cos();
        for &direction in self.sensor.beam_directions() {
            let hit = self
                .scene
                .statics
                .cast(origin, rotate(direction, rotation), max_range);
            out.push(hit.map_or(f32::INFINITY, |h| h.distance as f32));
        }
    }
}

impl Iterator for Simulator {
    type Item = Frame;
    fn next(&mut self) -> Option<Frame> {
        self.next_frame()
    }
}
