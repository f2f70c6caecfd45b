//! Built-in inputs compiled into the binary.

/// The built-in default scenario (`scenarios/default-street.ron`): a busy urban street.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/default-street.ron");

/// The name under which the built-in scenario appears in messages and reports.
pub const DEFAULT_SCENARIO_NAME: &str = "<built-in default-street.ron>";

use std::collections::BTreeMap;
use std::path::Path;

use sim::Scenario;
use sim::scenario::{ScenarioError, Template};

/// Reads a scenario file (or, for `None`, the built-in default) as a template, sets its
/// parameters (`overrides`, as from `--set`), parses and validates it: the scenario and
/// the file's text.
pub fn load_scenario(
    path: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
) -> Result<(Scenario, String), ScenarioError> {
    let (text, name) = match path {
        Some(p) => (sim::scenario::read_text(p)?, p.display().to_string()),
        None => (
            DEFAULT_SCENARIO.to_string(),
            DEFAULT_SCENARIO_NAME.to_string(),
        ),
    };
    let scenario = Template::parse(&text, &name)?.instantiate(overrides)?;
    Ok((scenario, text))
}
