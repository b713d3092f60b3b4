//! The seed inputs: every file in `examples/`, embedded at build time.

/// `(file name, text)` of each example model file.
pub const EXAMPLES: &[(&str, &str)] = &[
    (
        "braun1980-hydraulic.toml",
        include_str!("../../../examples/braun1980-hydraulic.toml"),
    ),
    (
        "braun1980-mechanical.toml",
        include_str!("../../../examples/braun1980-mechanical.toml"),
    ),
    (
        "two-dof-absorber.toml",
        include_str!("../../../examples/two-dof-absorber.toml"),
    ),
    (
        "five-axis-system.toml",
        include_str!("../../../examples/five-axis-system.toml"),
    ),
    (
        "five-axis-system-elastic.toml",
        include_str!("../../../examples/five-axis-system-elastic.toml"),
    ),
];

/// The system-file examples (for the system-file target).
pub fn system_examples() -> impl Iterator<Item = &'static (&'static str, &'static str)> {
    EXAMPLES.iter().filter(|(n, _)| n.starts_with("five-axis"))
}
