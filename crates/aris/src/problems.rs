//! Test problems with known solutions, shared by the tests, the examples and the docs.

use crate::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// Single degree of freedom: mass `m` (kg) on spring `k` (N/m) and damper `c` (N·s/m) to
/// ground, force input `f`, outputs `x`, `v`, `a` (displacement, velocity, acceleration).
/// Receptance `x/F = 1 / (k − mω² + icω)`.
pub fn sdof(m: f64, k: f64, c: f64) -> LinearModel {
    let mut lm = LinearModel::new();
    let z = lm.coordinate("z");
    for (name, kind) in [
        ("m", ElementKind::Inertia(m)),
        ("k", ElementKind::Spring(k)),
        ("c", ElementKind::Damper(c)),
    ] {
        lm.add(Element::new(name, kind, vec![(z, 1.0)]))
            .expect("valid SDOF parameters");
    }
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(z, 1.0)],
    })
    .expect("one input");
    for (name, unit, q) in [
        ("x", "m/N", Quantity::Displacement),
        ("v", "m/s/N", Quantity::Velocity),
        ("a", "m/s²/N", Quantity::Acceleration),
    ] {
        lm.add_output(Output::of(name, unit, q, vec![(z, 1.0)]))
            .expect("distinct outputs");
    }
    lm
}
