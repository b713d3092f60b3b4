//! Helpers shared by the unit tests.

/// SplitMix64 (Steele, Lea and Flood 2014) in [0, 1): a fixed, seedable stream for random
/// test models (any fixed stream would do; this one keeps the tests' cases as they were).
pub(crate) fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}
