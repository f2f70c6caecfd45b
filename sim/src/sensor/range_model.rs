//! From the distance to a surface to the range the LMS200 reports: loss of dark targets,
//! random dropouts, range noise and bias, quantisation to the range mode's unit, and the
//! valid interval. No return is `+inf` (REP 117).

use crate::sensor::SensorConfig;

/// Reflectivity at which [`SensorConfig::range_at_10pct`] is stated.
const REFERENCE_REFLECTIVITY: f64 = 0.1;

/// The range-measuring part of a sensor configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeModel {
    /// Quantisation step, metres.
    pub quantum: f64,
    /// Largest reportable range, metres.
    pub max_range: f64,
    /// Smallest reported range, metres.
    pub range_min: f64,
    /// Range noise, 1σ, metres.
    pub sigma_range: f64,
    /// Systematic offset, metres.
    pub range_bias: f64,
    /// Probability of a random dropout.
    pub dropout_probability: f64,
    /// Range at which a 10 % target is still seen, metres.
    pub range_at_10pct: f64,
}

impl RangeModel {
    /// The model of a configuration.
    pub fn new(config: &SensorConfig) -> RangeModel {
        RangeModel {
            quantum: config.range_mode.quantum(),
            max_range: config.range_mode.max_range(),
            range_min: config.range_min,
            sigma_range: config.sigma_range,
            range_bias: config.range_bias,
            dropout_probability: config.dropout_probability,
            range_at_10pct: config.range_at_10pct,
        }
    }

    /// Farthest distance at which a surface of `reflectivity` still returns, metres.
    pub fn detection_range(&self, reflectivity: f64) -> f64 {
        self.range_at_10pct * (reflectivity / REFERENCE_REFLECTIVITY).sqrt()
    }

    /// Quantises a range to the mode's unit (round to nearest) and applies the valid
    /// interval: `+inf` below `range_min` or above the largest reportable range.
    pub fn quantise(&self, range: f64) -> f32 {
        let steps = round(range / self.quantum);
        let quantised = steps * self.quantum;
        if !(quantised >= self.range_min && quantised <= self.max_range + 0.5 * self.quantum) {
            return f32::INFINITY;
        }
        quantised as f32
    }

    /// The reported range of a surface at `distance` metres of `reflectivity`, given the
    /// beam's standard normal `range_draw` and uniform `dropout_draw`.
    pub fn measure(
        &self,
        distance: f64,
        reflectivity: f64,
        range_draw: f64,
        dropout_draw: f64,
    ) -> f32 {
        if distance.is_nan()
            || distance > self.max_range
            || distance > self.detection_range(reflectivity)
            || dropout_draw < self.dropout_probability
        {
            return f32::INFINITY;
        }
        self.quantise(distance + self.range_bias + self.sigma_range * range_draw)
    }
}

/// `x.round()` (half away from zero), the same bit for bit, without the library call the
/// baseline x86-64 target makes for it: the integer part by truncation, then the exact
/// fractional part decides.
#[inline]
fn round(x: f64) -> f64 {
    // 2^52: from here on every f64 is a whole number.
    if x.abs() < 4_503_599_627_370_496.0 {
        let whole = (x as i64) as f64;
        let fraction = x - whole;
        if fraction >= 0.5 {
            whole + 1.0
        } else if fraction <= -0.5 {
            whole - 1.0
        } else {
            whole.copysign(x)
        }
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::round;

    #[test]
    fn round_is_the_library_round() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9.007_199_254_740_993e15,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        for k in 0..20_000 {
            let x = (k as f64 - 10_000.0) * 0.013_7 + 1e-4 * (k % 7) as f64;
            values.extend([x, x / 0.01, x * 1e6, 0.5 * k as f64, -0.5 * k as f64]);
        }
        for x in values {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round(f64::NAN).is_nan());
    }
}
