//! Shared by the integration tests.

/// Property-test case count: the default, or `PROPTEST_CASES` for a longer local search.
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
