//! Reading scenario files: RON text to a [`Scenario`], with syntax errors that name the
//! file, line and column (`scenarios/x.ron:12:5: expected a comma`), and
//! [`load_and_validate`], which also runs the semantic checks.

use std::path::Path;

use ron::extensions::Extensions;

use super::Scenario;
use super::validate::ValidationErrors;

/// Why a scenario file could not be read or parsed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is larger than [`super::MAX_FILE_BYTES`].
    #[error(
        "{path}: {bytes} bytes, more than the limit of {limit} bytes (64 MiB) for a scenario file",
        limit = super::MAX_FILE_BYTES
    )]
    TooLarge {
        /// The file.
        path: String,
        /// Its size (at least), bytes.
        bytes: u64,
    },
    /// A parameter override does not fit the scenario.
    #[error("{path}: {message}")]
    Parameter {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The text is not a valid scenario.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The file (or a name for text not from a file).
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        /// What is wrong.
        message: String,
    },
}

/// Why a scenario could not be used: it did not load, or it loaded but is not valid.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Reading or parsing failed.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The scenario parsed but has problems (every one is listed).
    #[error(transparent)]
    Invalid(#[from] ValidationErrors),
}

/// Parses scenario text; `name` (a path or a label) is used in error messages.
///
/// RON's `implicit_some` extension is on: an optional field may be written as its value
/// (`reflectivity: 0.5`) as well as `Some(0.5)`.
pub fn parse(text: &str, name: &str) -> Result<Scenario, LoadError> {
    let options = ron::Options::default().with_default_extension(Extensions::IMPLICIT_SOME);
    options.from_str(text).map_err(|error| LoadError::Syntax {
        path: name.to_string(),
        line: error.span.start.line.max(1),
        column: error.span.start.col.max(1),
        message: humanize(&error.code.to_string()),
    })
}

/// Reads and parses a scenario file.
pub fn load(path: &Path) -> Result<Scenario, LoadError> {
    let (text, name) = read(path)?;
    parse(&text, &name)
}

/// Reads, parses and validates a scenario file; validation problems carry the line of
/// their field.
pub fn load_and_validate(path: &Path) -> Result<Scenario, ScenarioError> {
    let (text, name) = read(path)?;
    parse_and_validate(&text, &name)
}

/// Parses and validates scenario text (`name` as in [`parse`]), its parameters
/// (`$name`) at their defaults (see [`super::Template`]).
pub fn parse_and_validate(text: &str, name: &str) -> Result<Scenario, ScenarioError> {
    super::Template::parse(text, name)?.instantiate(&Default::default())
}

fn read(path: &Path) -> Result<(String, String), LoadError> {
    let name = path.display().to_string();
    Ok((read_text(path)?, name))
}

/// Reads a scenario file's text, refusing one larger than [`super::MAX_FILE_BYTES`]
/// before reading it (and a pipe or growing file as soon as it passes the limit).
pub fn read_text(path: &Path) -> Result<String, LoadError> {
    use std::io::Read as _;
    let name = || path.display().to_string();
    let io = |source| LoadError::Io {
        path: name(),
        source,
    };
    let limit = super::MAX_FILE_BYTES;
    let file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    if size > limit {
        return Err(LoadError::TooLarge {
            path: name(),
            bytes: size,
        });
    }
    let mut text = String::new();
    let read = file.take(limit + 1).read_to_string(&mut text).map_err(io)?;
    if read as u64 > limit {
        return Err(LoadError::TooLarge {
            path: name(),
            bytes: read as u64,
        });
    }
    Ok(text)
}

/// ron's messages start with a capital ("Expected comma"); in `file:line:col: message`
/// a lower-case start reads better, and a few messages gain a hint.
fn humanize(message: &str) -> String {
    let mut chars = message.chars();
    let mut text = match chars.next() {
        Some(first) => first.to_lowercase().chain(chars).collect::<String>(),
        None => String::from("invalid scenario"),
    };
    if text.starts_with("expected comma") {
        text.push_str(" (between fields and list elements)");
    } else if text.starts_with("unexpected end of ron") {
        text = "unexpected end of the file: a bracket is not closed".to_string();
    }
    text
}
