//! [`Traffic`]: how much moving traffic a built scenario has, for the generator
//! ([`crate::generate`], per block) and the OpenStreetMap import ([`crate::osm`], in all).

use std::fmt;
use std::str::FromStr;

/// How much moving traffic a generated city or an imported map has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Traffic {
    /// No moving road users at all: only the ego moves.
    None,
    /// A generated city: about half a car, a quarter of a bike and one pedestrian per
    /// block; an import: 10 cars, 4 bikes, 15 pedestrians.
    Light,
    /// A generated city: about one car, half a bike and two pedestrians per block; an
    /// import: 30 cars, 10 bikes, 40 pedestrians.
    #[default]
    Medium,
    /// A generated city: about two cars, one bike and four pedestrians per block; an
    /// import: 60 cars, 20 bikes, 80 pedestrians.
    Heavy,
}

impl Traffic {
    /// Every level, from none to heavy.
    pub const ALL: [Traffic; 4] = [
        Traffic::None,
        Traffic::Light,
        Traffic::Medium,
        Traffic::Heavy,
    ];

    /// The level's name as written on the command line: `none`, `light`, `medium` or
    /// `heavy`.
    pub fn name(self) -> &'static str {
        match self {
            Traffic::None => "none",
            Traffic::Light => "light",
            Traffic::Medium => "medium",
            Traffic::Heavy => "heavy",
        }
    }

    /// Moving cars per block of a generated city.
    pub fn cars_per_block(self) -> f64 {
        match self {
            Traffic::None => 0.0,
            Traffic::Light => 0.5,
            Traffic::Medium => 1.0,
            Traffic::Heavy => 2.0,
        }
    }

    /// Moving bikes per block of a generated city.
    pub fn bikes_per_block(self) -> f64 {
        0.5 * self.cars_per_block()
    }

    /// Pedestrians per block of a generated city (the mid-block crossers among them).
    pub fn pedestrians_per_block(self) -> f64 {
        match self {
            Traffic::None => 0.0,
            Traffic::Light => 1.0,
            Traffic::Medium => 2.0,
            Traffic::Heavy => 4.0,
        }
    }

    /// How many (cars, bikes, pedestrians) an OpenStreetMap import asks for (fewer are
    /// placed when the network has no room for them; the import then warns).
    pub fn counts(self) -> (usize, usize, usize) {
        match self {
            Traffic::None => (0, 0, 0),
            Traffic::Light => (10, 4, 15),
            Traffic::Medium => (30, 10, 40),
            Traffic::Heavy => (60, 20, 80),
        }
    }
}

impl fmt::Display for Traffic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A traffic level that is not one of `none`, `light`, `medium`, `heavy`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown traffic level {value:?}: expected one of none, light, medium, heavy")]
pub struct ParseTrafficError {
    /// What was given.
    pub value: String,
}

impl FromStr for Traffic {
    type Err = ParseTrafficError;

    /// Parses `none`, `light`, `medium` or `heavy` (ASCII case and surrounding white
    /// space ignored).
    fn from_str(text: &str) -> Result<Traffic, ParseTrafficError> {
        Traffic::ALL
            .into_iter()
            .find(|level| level.name().eq_ignore_ascii_case(text.trim()))
            .ok_or_else(|| ParseTrafficError {
                value: text.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traffic_levels_parse_and_display() {
        for level in Traffic::ALL {
            assert_eq!(level.to_string().parse::<Traffic>(), Ok(level));
        }
        assert_eq!("Heavy".parse::<Traffic>(), Ok(Traffic::Heavy));
        assert_eq!(" None ".parse::<Traffic>(), Ok(Traffic::None));
        let error = "busy".parse::<Traffic>().unwrap_err();
        assert_eq!(
            error.to_string(),
            "unknown traffic level \"busy\": expected one of none, light, medium, heavy"
        );
    }
}
