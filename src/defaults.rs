//! Built-in inputs compiled into the binary, and the one scenario loader every command
//! uses: [`load_template`] reads a scenario file (or the built-in default) as a template,
//! [`load_scenario`] also sets its parameters and validates it.

/// The built-in default scenario (`scenarios/default-street.ron`): a busy urban street.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/default-street.ron");

/// The name under which the built-in scenario appears in messages and reports.
pub const DEFAULT_SCENARIO_NAME: &str = "<built-in default-street.ron>";

/// The built-in scene of `urbanscan calibrate-sensor` (`scenarios/sensor-hall.ron`): an
/// indoor floor like the Radish logs', with no moving objects.
pub const SENSOR_SCENE: &str = include_str!("../scenarios/sensor-hall.ron");

/// The name under which the built-in sensor scene appears in messages.
pub const SENSOR_SCENE_NAME: &str = "<built-in sensor-hall.ron>";

use std::collections::BTreeMap;
use std::path::Path;

use sim::Scenario;
use sim::scenario::{ScenarioError, Template};

/// A scenario file read and parsed as a template (its `$name` parameters not set yet).
#[derive(Clone, Debug)]
pub struct ScenarioFile {
    /// The name in messages: the path, or [`DEFAULT_SCENARIO_NAME`].
    pub name: String,
    /// The file's text.
    pub text: String,
    /// The parsed template.
    pub template: Template,
}

/// Reads a scenario file (or, for `None`, the built-in default) and parses it as a
/// template.
pub fn load_template(path: Option<&Path>) -> Result<ScenarioFile, ScenarioError> {
    let (text, name) = match path {
        Some(p) => (sim::scenario::read_text(p)?, p.display().to_string()),
        None => (
            DEFAULT_SCENARIO.to_string(),
            DEFAULT_SCENARIO_NAME.to_string(),
        ),
    };
    let template = Template::parse(&text, &name)?;
    Ok(ScenarioFile {
        name,
        text,
        template,
    })
}

/// Reads a scenario file (or, for `None`, the built-in default) as a template, sets its
/// parameters (`overrides`), parses and validates it: the scenario and the file's text.
pub fn load_scenario(
    path: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
) -> Result<(Scenario, String), ScenarioError> {
    let file = load_template(path)?;
    let scenario = file.template.instantiate(overrides)?;
    Ok((scenario, file.text))
}

/// The scene of a sensor calibration: a scenario file, or for `None` the built-in
/// [`SENSOR_SCENE`], parsed and validated with its parameters at their defaults.
pub fn load_sensor_scene(path: Option<&Path>) -> Result<Scenario, ScenarioError> {
    match path {
        Some(p) => load_scenario(Some(p), &BTreeMap::new()).map(|(scenario, _)| scenario),
        None => Template::parse(SENSOR_SCENE, SENSOR_SCENE_NAME)?.instantiate(&BTreeMap::new()),
    }
}
