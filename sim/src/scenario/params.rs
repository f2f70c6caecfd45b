//! Scenario templates: named numeric parameters, used as `$name` in the file and set from
//! the command line.
//!
//! A scenario declares its parameters with defaults in its `params` map
//! (`params: { "ego.speed": 8.0 }`) and uses them wherever a number goes
//! (`speed: Constant($ego.speed)`). A name is a letter or `_` followed by letters, digits,
//! `_` and `.`. [`Template::parse`] finds the references (outside strings and comments),
//! reads the declared defaults, and [`Template::instantiate`] substitutes the values (the
//! defaults, or overrides such as `--set ego.speed=12.5`) before the ordinary parse and
//! validation. Lines never change, so every later message still points at the right
//! line, and columns are mapped back to the template's own.
//!
//! Errors name the file, line and column of a reference to an undeclared parameter, and
//! the parameter of an override the scenario does not declare (listing those it does).

use std::collections::BTreeMap;

use super::Scenario;
use super::load::{LoadError, ScenarioError, parse};
use super::validate::validate_source;

/// A `$name` reference in the text.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// The parameter's name (without `$`).
    pub name: String,
    /// Byte offset of the `$`.
    offset: usize,
    /// Byte length of `$name`.
    len: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters) of the `$`.
    pub column: usize,
}

/// A scenario file with its parameters, ready to be instantiated with values.
#[derive(Clone, Debug)]
pub struct Template {
    text: String,
    name: String,
    references: Vec<Reference>,
    defaults: BTreeMap<String, f64>,
}

fn is_name_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '.'
}

/// Finds the `$name` references outside string literals and comments.
fn references(text: &str) -> Vec<Reference> {
    let mut found = Vec::new();
    let mut chars = text.char_indices().peekable();
    let (mut line, mut column) = (1usize, 0usize);
    let mut in_string = false;
    let mut line_comment = false;
    let mut block_comments = 0usize;
    let mut previous = '\0';
    while let Some((offset, c)) = chars.next() {
        column += 1;
        if c == '\n' {
            line += 1;
            column = 0;
            line_comment = false;
            previous = c;
            continue;
        }
        if line_comment {
            continue;
        }
        if block_comments > 0 {
            if previous == '*' && c == '/' {
                block_comments -= 1;
                previous = '\0';
                continue;
            }
            if previous == '/' && c == '*' {
                block_comments += 1;
                previous = '\0';
                continue;
            }
            previous = c;
            continue;
        }
        if in_string {
            if c == '\\' {
                // Skip the escaped character (never a newline in valid RON).
                if chars.next().is_some() {
                    column += 1;
                }
            } else if c == '"' {
                in_string = false;
            }
            previous = c;
            continue;
        }
        match c {
            '"' => in_string = true,
            '/' if chars.peek().map(|&(_, n)| n) == Some('/') => line_comment = true,
            '/' if chars.peek().map(|&(_, n)| n) == Some('*') => {
                block_comments = 1;
                chars.next();
                column += 1;
                previous = '\0';
                continue;
            }
            '$' => {
                let start_column = column;
                let mut name = String::new();
                if let Some(&(_, first)) = chars.peek()
                    && is_name_start(first)
                {
                    while let Some(&(_, n)) = chars.peek() {
                        if !is_name_char(n) {
                            break;
                        }
                        name.push(n);
                        chars.next();
                        column += 1;
                    }
                }
                // A trailing '.' belongs to the text after the name, not to the name.
                while name.ends_with('.') {
                    name.pop();
                }
                found.push(Reference {
                    len: 1 + name.len(),
                    name,
                    offset,
                    line,
                    column: start_column,
                });
                // The popped dots (if any) are plain text again: re-scan is unnecessary,
                // as dots carry no meaning to this scanner.
            }
            _ => {}
        }
        previous = c;
    }
    found
}

/// Why a template could not be instantiated.
fn parameter_error(name: &str, line: usize, column: usize, message: String) -> LoadError {
    LoadError::Syntax {
        path: name.to_string(),
        line,
        column,
        message,
    }
}

/// Formats a value so that RON reads back exactly the same `f64`.
/// Whole numbers are written without a fraction, so that they also fit integer fields.
fn number(value: f64) -> String {
    if value.fract() == 0.0 && value.abs() < 1e15 && !(value == 0.0 && value.is_sign_negative()) {
        format!("{value:.0}")
    } else {
        format!("{value:?}")
    }
}

impl Template {
    /// Reads the parameters and references of scenario text; `name` (a path or a label)
    /// is used in messages. Fails on a syntax error, on a reference to an undeclared
    /// parameter (with its line and column), and on a `$` that names nothing.
    pub fn parse(text: &str, name: &str) -> Result<Template, LoadError> {
        let references = references(text);
        if let Some(bad) = references.iter().find(|r| r.name.is_empty()) {
            return Err(parameter_error(
                name,
                bad.line,
                bad.column,
                "`$` must be followed by a parameter name (a letter or `_`, then letters, \
                 digits, `_` or `.`)"
                    .to_string(),
            ));
        }
        // Parse once with every reference replaced by a zero of the same width, to read
        // the declared parameters; columns are unchanged.
        let mut placeholder = String::with_capacity(text.len());
        let mut last = 0;
        for reference in &references {
            placeholder.push_str(text.get(last..reference.offset).unwrap_or(""));
            placeholder.push('0');
            placeholder.extend(std::iter::repeat_n(' ', reference.len - 1));
            last = reference.offset + reference.len;
        }
        placeholder.push_str(text.get(last..).unwrap_or(""));
        let scenario = parse(&placeholder, name)?;
        let defaults = scenario.params;
        if let Some(unknown) = references.iter().find(|r| !defaults.contains_key(&r.name)) {
            return Err(parameter_error(
                name,
                unknown.line,
                unknown.column,
                format!(
                    "`${}` is not a declared parameter ({})",
                    unknown.name,
                    declared(&defaults)
                ),
            ));
        }
        Ok(Template {
            text: text.to_string(),
            name: name.to_string(),
            references,
            defaults,
        })
    }

    /// Reads a scenario file as a template.
    pub fn load(path: &std::path::Path) -> Result<Template, LoadError> {
        let text = super::read_text(path)?;
        Template::parse(&text, &path.display().to_string())
    }

    /// The declared parameters and their defaults.
    pub fn defaults(&self) -> &BTreeMap<String, f64> {
        &self.defaults
    }

    /// True when the file uses `$param` somewhere.
    pub fn uses(&self, param: &str) -> bool {
        self.references.iter().any(|r| r.name == param)
    }

    /// The file or label given to [`Template::parse`].
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The effective parameter values: the defaults with `overrides` applied. Fails when
    /// an override names a parameter the scenario does not declare, or is not finite.
    pub fn values(
        &self,
        overrides: &BTreeMap<String, f64>,
    ) -> Result<BTreeMap<String, f64>, LoadError> {
        let mut values = self.defaults.clone();
        for (key, &value) in overrides {
            let Some(slot) = values.get_mut(key) else {
                return Err(LoadError::Parameter {
                    path: self.name.clone(),
                    message: format!(
                        "--set {key}: the scenario has no parameter `{key}` ({})",
                        declared(&self.defaults)
                    ),
                });
            };
            if !value.is_finite() {
                return Err(LoadError::Parameter {
                    path: self.name.clone(),
                    message: format!("--set {key}={value}: the value must be a finite number"),
                });
            }
            *slot = value;
        }
        Ok(values)
    }

    /// The scenario with the parameters set (defaults, then `overrides`), parsed and
    /// validated; its `params` holds the values used.
    pub fn instantiate(
        &self,
        overrides: &BTreeMap<String, f64>,
    ) -> Result<Scenario, ScenarioError> {
        let values = self.values(overrides)?;
        let (text, shifts) = self.substitute(&values);
        let mut scenario = parse(&text, &self.name).map_err(|e| shift_back(e, &shifts))?;
        scenario.params = values;
        validate_source(&scenario, &text, &self.name)?;
        Ok(scenario)
    }

    /// The text with every reference replaced by its value, and for each replacement its
    /// line, the column just after it in the new text, and how many characters longer
    /// the value is than the reference.
    fn substitute(&self, values: &BTreeMap<String, f64>) -> (String, Vec<(usize, usize, isize)>) {
        let mut text = String::with_capacity(self.text.len() + 16 * self.references.len());
        let mut shifts = Vec::new();
        let mut last = 0;
        let mut line_growth: (usize, isize) = (0, 0);
        for reference in &self.references {
            text.push_str(self.text.get(last..reference.offset).unwrap_or(""));
            let value = number(values.get(&reference.name).copied().unwrap_or(0.0));
            text.push_str(&value);
            last = reference.offset + reference.len;
            if line_growth.0 != reference.line {
                line_growth = (reference.line, 0);
            }
            let growth = value.len() as isize - reference.len as isize;
            let end_column = (reference.column as isize + line_growth.1) as usize + value.len();
            line_growth.1 += growth;
            shifts.push((reference.line, end_column, growth));
        }
        text.push_str(self.text.get(last..).unwrap_or(""));
        (text, shifts)
    }
}

/// A syntax error's column in the substituted text mapped back to the template's.
fn shift_back(error: LoadError, shifts: &[(usize, usize, isize)]) -> LoadError {
    match error {
        LoadError::Syntax {
            path,
            line,
            column,
            message,
        } => {
            let growth: isize = shifts
                .iter()
                .filter(|&&(l, end, _)| l == line && end <= column)
                .map(|&(_, _, g)| g)
                .sum();
            LoadError::Syntax {
                path,
                line,
                column: (column as isize - growth).max(1) as usize,
                message,
            }
        }
        other => other,
    }
}

fn declared(defaults: &BTreeMap<String, f64>) -> String {
    if defaults.is_empty() {
        "it declares none in `params`".to_string()
    } else {
        let names: Vec<&str> = defaults.keys().map(String::as_str).collect();
        format!("declared: {}", names.join(", "))
    }
}

/// Parses `KEY=VALUE` as given to `--set`.
pub fn parse_override(text: &str) -> Result<(String, f64), String> {
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| format!("--set {text}: expected KEY=VALUE, such as ego.speed=12.5"))?;
    let key = key.trim();
    let mut chars = key.chars();
    if !(chars.next().is_some_and(is_name_start) && chars.all(is_name_char)) {
        return Err(format!("--set {text}: `{key}` is not a parameter name"));
    }
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("--set {text}: `{}` is not a number", value.trim()))?;
    if !value.is_finite() {
        return Err(format!("--set {text}: the value must be finite"));
    }
    Ok((key.to_string(), value))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEMPLATE: &str = r#"(
    name: "t", // a comment with $not_a_param
    description: "costs $5 /* no comment */",
    duration: $duration,
    params: { "ego.speed": 8.0, "duration": 2.0 },
    /* block $comment */
    ego: (route: [(0.0, 0.0), (100.0, 0.0)], speed: Constant($ego.speed)),
)"#;

    #[test]
    fn finds_references_outside_strings_and_comments() {
        let refs = references(TEMPLATE);
        let names: Vec<&str> = refs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["duration", "ego.speed"]);
        assert_eq!((refs[0].line, refs[0].column), (4, 15));
        assert_eq!((refs[1].line, refs[1].column), (7, 62));
    }

    #[test]
    fn defaults_and_overrides_are_substituted() {
        let template = Template::parse(TEMPLATE, "t.ron").unwrap();
        assert!(template.uses("ego.speed"));
        assert!(!template.uses("speed"));
        let scenario = template.instantiate(&BTreeMap::new()).unwrap();
        assert_eq!(scenario.duration, 2.0);
        assert_eq!(
            scenario.ego.speed,
            super::super::SpeedProfile::Constant(8.0)
        );
        let overrides = BTreeMap::from([("ego.speed".to_string(), 0.1 + 0.2)]);
        let scenario = template.instantiate(&overrides).unwrap();
        assert_eq!(
            scenario.ego.speed,
            super::super::SpeedProfile::Constant(0.1 + 0.2)
        );
        assert_eq!(scenario.params["ego.speed"], 0.1 + 0.2);
    }

    #[test]
    fn unknown_reference_names_line_and_column() {
        let text = TEMPLATE.replace("Constant($ego.speed)", "Constant($ego.sped)");
        let error = Template::parse(&text, "t.ron").unwrap_err().to_string();
        assert!(
            error.starts_with("t.ron:7:62: `$ego.sped` is not a declared parameter"),
            "{error}"
        );
        assert!(error.contains("declared: duration, ego.speed"), "{error}");
    }

    #[test]
    fn unknown_override_lists_the_declared_ones() {
        let template = Template::parse(TEMPLATE, "t.ron").unwrap();
        let overrides = BTreeMap::from([("ego.sped".to_string(), 1.0)]);
        let error = template.instantiate(&overrides).unwrap_err().to_string();
        assert!(error.contains("no parameter `ego.sped`"), "{error}");
        assert!(error.contains("duration, ego.speed"), "{error}");
    }

    #[test]
    fn syntax_error_columns_refer_to_the_template() {
        // A value much longer than its reference, then an error later on the same line.
        let text = TEMPLATE.replace("Constant($ego.speed))", "Constant($ego.speed) x)");
        let template = Template::parse(&text, "t.ron");
        // The placeholder parse already fails, at the template's own column.
        let error = template.unwrap_err().to_string();
        assert!(error.starts_with("t.ron:7:"), "{error}");
        let column: usize = error.split(':').nth(2).unwrap().parse().unwrap();
        assert_eq!(
            column,
            text.lines().nth(6).unwrap().find(" x)").unwrap() + 2
        );
    }

    #[test]
    fn numbers_round_trip() {
        for value in [0.1 + 0.2, 1e-7, -3.0, 12.5, 1e300, 0.0, -0.0, 7.0] {
            let text = number(value);
            let parsed: f64 = ron::from_str(&text).unwrap();
            assert_eq!(parsed.to_bits(), value.to_bits(), "{text}");
        }
    }

    #[test]
    fn overrides_parse() {
        assert_eq!(
            parse_override("ego.speed=12.5"),
            Ok(("ego.speed".into(), 12.5))
        );
        assert!(parse_override("ego.speed").is_err());
        assert!(
            parse_override("ego.speed=fast")
                .unwrap_err()
                .contains("`fast`")
        );
        assert!(parse_override("9x=1").is_err());
        assert!(parse_override("x=inf").is_err());
    }
}
