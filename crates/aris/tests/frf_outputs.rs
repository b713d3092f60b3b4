//! The outputs of `FrfPlan::eval_into` are written once, never zero-filled first: every path
//! must write every element of every channel. Checked by handing each path output vectors
//! whose memory is poisoned with NaN (the vectors are cleared and their capacity reused, so an
//! element a path failed to write would still be NaN): the result must equal the fresh
//! evaluation bit for bit (`==` on `C64` fails on NaN), and the direct reference to 1e-9 of
//! the channel's size (the paths' promise, tests/frf_paths.rs). Sweeps span several parallel
//! chunks (4096 frequencies each) with a tail block, and include points each path refuses
//! (recomputed by the direct path). Also: an error leaves the vectors empty, and
//! `frequency_response_shared` shares the caller's frequencies.

use std::sync::Arc;

use aris::frf::{
    frequency_response_shared, frequency_response_with, FrfOptions, FrfPlan, Method, Path, C64,
};
use aris::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};
use aris::Error;

const TAU: f64 = std::f64::consts::TAU;

/// Every displacement output of `lm` from input 0.
fn displacement_pairs(lm: &LinearModel) -> Vec<(usize, usize)> {
    (0..lm.outputs().len())
        .filter(|&o| lm.outputs()[o].name.starts_with("d_"))
        .map(|o| (o, 0))
        .collect()
}

#[path = "common/models.rs"]
mod models;
use models::{bench_model, sdofs};

/// A linear sweep of `points` over `lo … hi` Hz (several chunks and a tail block).
fn grid(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    (0..points)
        .map(|k| lo + (hi - lo) * k as f64 / (points - 1) as f64)
        .collect()
}

/// Evaluates `method` into NaN-poisoned reused vectors and checks: the memory was reused
/// (so the poison was there), every element equals the fresh `eval` bit for bit, and the
/// direct path to 1e-9 of the channel's largest |H|. Returns the path used.
fn poisoned_equals_fresh(
    lm: &LinearModel,
    pairs: &[(usize, usize)],
    hz: &[f64],
    method: Method,
) -> Path {
    let opts = FrfOptions {
        method,
        points_hint: Some(hz.len()),
        ..FrfOptions::default()
    };
    let plan = FrfPlan::new(lm, pairs, &opts).unwrap();
    let fresh = plan.eval(hz).unwrap();
    let nan = C64::new(f64::NAN, f64::NAN);
    let mut out: Vec<Vec<C64>> = (0..pairs.len()).map(|_| vec![nan; hz.len() + 5]).collect();
    let ptrs: Vec<*const C64> = out.iter().map(|v| v.as_ptr()).collect();
    let used = plan.eval_into(hz, &mut out).unwrap();
    assert_eq!(used, fresh.method);
    let direct = frequency_response_with(
        lm,
        pairs,
        hz,
        &FrfOptions {
            method: Method::Direct,
            ..FrfOptions::default()
        },
    )
    .unwrap();
    for ch in 0..pairs.len() {
        assert_eq!(out[ch].as_ptr(), ptrs[ch], "the capacity was reused");
        assert_eq!(out[ch].len(), hz.len());
        assert!(
            out[ch] == fresh.channels[ch].values,
            "{method:?}, channel {ch}"
        );
        let d = &direct.channels[ch].values;
        let scale = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for (p, (a, b)) in out[ch].iter().zip(d).enumerate() {
            assert!(
                (a - b).norm() <= 1e-9 * scale,
                "{method:?}, channel {ch}, {} Hz: {a} vs {b}",
                hz[p]
            );
        }
    }
    used.path
}

/// The small path (3 coordinates), with points where the first pivot nearly vanishes
/// (coordinate 0 lightly damped and tuned there: the guard refuses them, the direct path
/// solves them), several chunks, a tail block, two channels.
#[test]
fn small_path_writes_every_element_of_a_reused_output() {
    let (k, k01) = (4.0e4, 2.0e3);
    let mut lm = sdofs(3, 1.0, k, 0.0);
    for (name, kind, on) in [
        ("c0", ElementKind::Damper(1e-3), vec![(0, 1.0)]),
        ("c1", ElementKind::Damper(3.0), vec![(1, 1.0)]),
        ("c2", ElementKind::Damper(5.0), vec![(2, 1.0)]),
        ("k01", ElementKind::Spring(k01), vec![(0, 1.0), (1, -1.0)]),
        ("k12", ElementKind::Spring(2.0e3), vec![(1, 1.0), (2, -1.0)]),
    ] {
        lm.add(Element::new(name, kind, on)).unwrap();
    }
    lm.add_output(Output::of(
        "v1",
        "m/(s N)",
        Quantity::Velocity,
        vec![(1, 1.0)],
    ))
    .unwrap();
    let mut hz = grid(0.5, 80.0, 2 * 4096 + 3 * 16 + 5);
    for i in [3, 4096 + 17, hz.len() - 2] {
        hz[i] = (k + k01).sqrt() / TAU;
    }
    let pairs = [(0, 0), (1, 0)];
    assert_eq!(
        poisoned_equals_fresh(&lm, &pairs, &hz, Method::Small),
        Path::SmallDirect
    );
    assert_eq!(
        poisoned_equals_fresh(&lm, &pairs, &hz, Method::Direct),
        Path::Direct
    );
}

/// The modal path on the benchmark's 24-coordinate model (all 24 displacements: two groups
/// of 12 columns), and the component-mode request on it (whatever path it takes).
#[test]
fn modal_path_writes_every_element_of_a_reused_output() {
    let lm = bench_model(24);
    let pairs = displacement_pairs(&lm);
    assert_eq!(pairs.len(), 24);
    let mut hz = grid(1.0, 2000.0, 2 * 4096 + 8 * 3 + 5);
    let modes = aris::modes::modes(&lm).unwrap();
    for (i, m) in modes.modes.iter().take(6).enumerate() {
        hz[1000 * i + 7] = m.damped_frequency_hz;
    }
    assert_eq!(
        poisoned_equals_fresh(&lm, &pairs, &hz, Method::Modal),
        Path::Modal
    );
    let short = &hz[..700];
    poisoned_equals_fresh(&lm, &pairs[..3], short, Method::ComponentModes);
}

/// The proportional form with lightly damped identical modes: points on the resonance are
/// within the pole's resolution, refused by the kernel and solved directly, into poisoned
/// memory.
#[test]
fn modal_refused_points_are_recomputed_into_a_reused_output() {
    let (m, k) = (1.0, 1.0e4);
    let lm = sdofs(12, m, k, 1e-5);
    let mut hz = grid(1.0, 40.0, 4096 + 8 * 5 + 3);
    let f0 = (k / m).sqrt() / TAU;
    for i in [0, 9, 4096 + 20] {
        hz[i] = f0;
    }
    assert_eq!(
        poisoned_equals_fresh(&lm, &[(0, 0)], &hz, Method::Modal),
        Path::Modal
    );
}

/// An error (a rigid-body mode hit at 0 Hz, in the second chunk) leaves the output vectors
/// empty, never partly written or uninitialised.
#[test]
fn an_error_leaves_the_outputs_empty() {
    let mut lm = LinearModel::new();
    let z = lm.coordinate("z");
    lm.add(Element::new("m", ElementKind::Inertia(2.0), vec![(z, 1.0)]))
        .unwrap();
    lm.add(Element::new("c", ElementKind::Damper(3.0), vec![(z, 1.0)]))
        .unwrap();
    lm.add_input(Input {
        name: "f".into(),
        on: vec![(z, 1.0)],
    })
    .unwrap();
    lm.add_output(Output::of(
        "x",
        "m/N",
        Quantity::Displacement,
        vec![(z, 1.0)],
    ))
    .unwrap();
    let mut hz = grid(1.0, 10.0, 3 * 4096);
    hz[5000] = 0.0;
    for method in [Method::Small, Method::Direct] {
        let plan = FrfPlan::new(
            &lm,
            &[(0, 0)],
            &FrfOptions {
                method,
                ..FrfOptions::default()
            },
        )
        .unwrap();
        let mut out = vec![vec![C64::new(1.0, 2.0); 10]];
        let e = plan.eval_into(&hz, &mut out).unwrap_err();
        assert_eq!(e, Error::SingularSystem { frequency_hz: 0.0 });
        assert!(out[0].is_empty());
    }
}

/// `frequency_response_shared` keeps the caller's frequencies (the same allocation), and its
/// values are those of `frequency_response_with` (which copies them).
#[test]
fn shared_frequencies_are_not_copied() {
    let lm = sdofs(2, 1.0, 1.0e4, 2.0);
    let hz: Arc<[f64]> = grid(1.0, 50.0, 5000).into();
    let opts = FrfOptions::default();
    let a = frequency_response_shared(&lm, &[(0, 0)], hz.clone(), &opts).unwrap();
    assert!(Arc::ptr_eq(&a.frequencies_hz, &hz));
    let b = frequency_response_with(&lm, &[(0, 0)], &hz, &opts).unwrap();
    assert!(!Arc::ptr_eq(&b.frequencies_hz, &hz));
    assert_eq!(a, b);
}
