//! The static scene of a simulated run, logged once: the outlines of buildings, furniture
//! and parked cars by class, the agents' and the ego's routes, and the ego's outline in the
//! sensor space.

use rerun::LineStrips2D;

use super::ego::EgoShape;
use super::observer::RunLogger;
use super::shapes::{self, Rigid};
use super::widths::{self, ui};
use super::{colours, entities};

/// What the logging thread needs of the simulator, taken once at the start.
pub(super) struct Scene {
    pub(super) outlines: Vec<(sim::Class, u32, Vec<sim::Vec2>)>,
    pub(super) scenario: sim::Scenario,
}

impl RunLogger {
    /// The static scene: outlines by class, routes.
    pub(super) fn log_scene(&mut self, scene: &Scene) {
        let outlines = &scene.outlines;
        let layers = [
            (entities::BUILDINGS, &[sim::Class::Building][..]),
            (
                entities::FURNITURE,
                &[
                    sim::Class::Pole,
                    sim::Class::Tree,
                    sim::Class::Bin,
                    sim::Class::BusShelter,
                ][..],
            ),
            (entities::PARKED, &[sim::Class::Car][..]),
        ];
        for (path, classes) in layers {
            let chosen: Vec<&(sim::Class, u32, Vec<sim::Vec2>)> = outlines
                .iter()
                .filter(|(class, _, _)| classes.contains(class))
                .collect();
            // No labels: the class shows by colour (the legend), and on hover.
            let strips =
                LineStrips2D::new(chosen.iter().map(|(_, _, polygon)| shapes::closed(polygon)))
                    .with_class_ids(chosen.iter().map(|(class, _, _)| u16::from(class.id())))
                    .with_show_labels(false)
                    .with_radii([ui(widths::STATIC)]);
            self.recorder.log_static(path, &strips);
        }
        let scenario = &scene.scenario;
        let to_f32 = |route: &[sim::Vec2]| -> Vec<[f32; 2]> {
            route.iter().map(|p| [p[0] as f32, p[1] as f32]).collect()
        };
        let agents = LineStrips2D::new(scenario.agents.iter().map(|a| {
            let mut route = to_f32(&a.route);
            if a.looping
                && let Some(first) = route.first().copied()
            {
                route.push(first);
            }
            route
        }))
        .with_colors([colours::ROUTE])
        .with_show_labels(false)
        .with_radii([ui(widths::ROUTE)]);
        self.recorder.log_static(entities::AGENT_ROUTES, &agents);
        let ego_route = LineStrips2D::new([to_f32(&scenario.ego.route)])
            .with_colors([colours::ROUTE])
            .with_show_labels(false)
            .with_radii([ui(widths::EGO_ROUTE)]);
        self.recorder.log_static(entities::EGO_ROUTE, &ego_route);

        self.ego = EgoShape::of(scenario.ego.outline_shape());
        self.sensor_from_vehicle = Rigid::from(scenario.ego.mount).inverse();
        let outline = self.ego.outline(&self.sensor_from_vehicle);
        let path = self.recorder.sensor.ego_outline.clone();
        self.recorder.log_static(
            path,
            &LineStrips2D::new([outline])
                .with_colors([colours::EGO])
                .with_radii([ui(widths::EGO)]),
        );
    }
}
