//! A textbook model shared by the frequency-response tests (included with
//! `#[path = "common/sdofs.rs"] mod sdofs;`).
#![allow(dead_code)]

use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// `count` uncoupled, identical SDOFs (m, k, c): one input on all of them, one output summing
/// their displacements, so H(iω) = count / (k − ω²m + iωc) exactly.
pub fn sdofs(count: usize, m: f64, k: f64, c: f64) -> LinearModel {
    let mut lm = LinearModel::new();
    for i in 0..count {
        let z = lm.coordinate(&format!("z{i}"));
        for (kind, name) in [
            (ElementKind::Inertia(m), "m"),
            (ElementKind::Spring(k), "k"),
            (ElementKind::Damper(c), "c"),
        ] {
            lm.add(Element::new(format!("{name}{i}"), kind, vec![(z, 1.0)]))
                .unwrap();
        }
    }
    lm.add_input(Input {
        name: "f".into(),
        on: (0..count).map(|i| (i, 1.0)).collect(),
    })
    .unwrap();
    lm.add_output(Output::of(
        "x",
        "m/N",
        Quantity::Displacement,
        (0..count).map(|i| (i, 1.0)).collect(),
    ))
    .unwrap();
    lm
}
