//! Slider and number-field limits of a parameter. The number field accepts the whole
//! physical range the library validates (`aris::config::PhysicalRange`, by unit); the slider
//! spans a useful part of it around the file's value: a decade either way on a log scale
//! (mass, stiffness, damping and lengths scale multiplicatively), clamped to the physical
//! range. A parameter written as 0 has no slider (no log scale reaches 0): type its value.
//! The server checks every value again with the file's own validation, so these limits only
//! guide the page.

use aris::config::PhysicalRange;
use serde::Serialize;

/// How far the slider reaches either side of the file's value (a factor).
pub const SLIDER_SPAN: f64 = 10.0;

/// Limits of one parameter's controls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SliderRange {
    /// Smallest magnitude the file's validation accepts (0 where the unit has no range).
    pub min: f64,
    /// Largest finite value it accepts.
    pub max: f64,
    /// Slider ends (log scale), or `None` for no slider.
    pub slider: Option<(f64, f64)>,
}

/// The limits of a parameter with the file's `value` and SI `unit`.
pub fn slider_range(value: f64, unit: &str) -> SliderRange {
    let (min, max) = match PhysicalRange::ALL.iter().find(|r| r.unit == unit) {
        Some(r) => (r.min, r.max),
        // A ratio (`zeta_tot`) or a speed (`rpm`): the library states no range by unit.
        None if unit == "1" => (0.0, 1.0),
        None => (0.0, f64::MAX),
    };
    let slider = (value > 0.0 && value.is_finite()).then(|| {
        let lo = (value / SLIDER_SPAN).max(if min > 0.0 { min } else { f64::MIN_POSITIVE });
        let hi = (value * SLIDER_SPAN).min(max);
        (lo, hi)
    });
    SliderRange { min, max, slider }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_slider_is_a_decade_either_way_inside_the_physical_range() {
        let r = slider_range(1.27, "kg");
        assert_eq!(r.slider, Some((0.127, 12.7)));
        assert_eq!((r.min, r.max), (1e-9, 1e9));
        // Near the top of the range the slider is clamped to it.
        assert_eq!(slider_range(5e8, "kg").slider.unwrap().1, 1e9);
        assert_eq!(slider_range(0.0, "N/m").slider, None);
        assert_eq!(slider_range(0.002, "1").slider.unwrap().1, 0.02);
    }
}
