//! The one writer of scenario files: a [`Scenario`] as RON text, optionally under a
//! header of `//` comment lines, in one of two [`Layout`]s.
//!
//! [`sim::scenario::parse`] reads the text back to an equal scenario (every number is
//! written in its shortest form that reads back to the same `f64`). The same scenario,
//! header and layout always give the same text, byte for byte.

use sim::Scenario;

/// How the RON body is laid out. Both write every field out, without struct names, with
/// `\n` line ends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// Four-space indents, one array element a line: generated cities, the reference
    /// city, scenarios written from Python.
    #[default]
    Expanded,
    /// Two-space indents, arrays of numbers on one line: OpenStreetMap imports, whose
    /// polygons have many points.
    Compact,
}

/// Scenario text in the [`Layout::Expanded`] layout, without a header: what
/// `urbanscan generate` writes.
///
/// Serialising a [`Scenario`] cannot fail (plain data with string map keys); should the
/// RON serialiser ever report an error, the text is a RON comment naming it, which does
/// not parse as a scenario.
pub fn to_ron(scenario: &Scenario) -> String {
    write(scenario, &[], Layout::Expanded)
}

/// Scenario text: each line of `header` as a `// ` comment line, then (after an empty
/// line, when there is a header) the scenario in `layout`, ending with a line end. On a
/// serialiser error (see [`to_ron`]) the body is a RON comment naming it.
pub fn write(scenario: &Scenario, header: &[String], layout: Layout) -> String {
    let mut text = String::new();
    for line in header {
        text.push_str("// ");
        text.push_str(line);
        text.push('\n');
    }
    if !header.is_empty() {
        text.push('\n');
    }
    let config = ron::ser::PrettyConfig::new()
        .new_line("\n".to_string())
        .struct_names(false);
    let config = match layout {
        Layout::Expanded => config.indentor("    ".to_string()),
        Layout::Compact => config.indentor("  ".to_string()).compact_arrays(true),
    };
    match ron::ser::to_string_pretty(scenario, config) {
        Ok(body) => text.push_str(&body),
        Err(error) => text.push_str(&format!(
            "// the scenario could not be written as RON: {error}"
        )),
    }
    text.push('\n');
    text
}
