//! The Monte Carlo kernel of `band_responses` with `Method::Modal` (values set on the file's
//! validated rig, M, C, K written straight into a dense sink, pole–residue per design; see
//! `aris::frf::batch`) against the general path (`Method::Auto`: every design rebuilt from
//! the file through its validation, the engine's plan) and against the file's validation.

use aris::frf::{Method, C64};
use aris::montecarlo::{draw, Distribution, Sampling};
use aris::params::ParameterSpace;
use aris::study::band_responses;

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../examples/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

type Curves = Vec<Result<Vec<C64>, String>>;

fn run(
    space: &ParameterSpace,
    samples: &[Vec<f64>],
    params: &[usize],
    freqs: &[f64],
    method: Method,
    threads: usize,
) -> Curves {
    let design = |i: usize| -> Vec<(usize, f64)> {
        params
            .iter()
            .copied()
            .zip(samples[i].iter().copied())
            .collect()
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            band_responses(
                space,
                samples.len(),
                &design,
                "transmissibility",
                "f_r",
                freqs,
                method,
                &|_, h: &[C64]| h.to_vec(),
                &|_| {},
            )
            .unwrap()
        })
}

/// Wide tolerances (±30 % at 3σ on every isolator value and the rig masses) on both Table 2
/// rigs, 300 designs × 400 frequencies 1 … 80 Hz plus the 4Ω point: the kernel's curves equal
/// the general path's to 1e-9 of each design's largest |T| (the promise of `band_responses`
/// for its non-`Auto` paths; measured: 3e-10, the two paths' rounding near the notch and the
/// resonance), bit-identical at 1 and 2 threads.
#[test]
fn the_kernel_equals_the_general_path_on_random_designs_of_both_rigs() {
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        let space = ParameterSpace::from_toml(&example(file)).unwrap();
        let params: Vec<usize> = (0..space.parameters().len())
            .filter(|&i| {
                let p = &space.parameters()[i];
                (p.path.starts_with("isolator.") || p.path == "rig.m_r" || p.path == "rig.m_f")
                    && p.value > 0.0
                    && !p.path.ends_with("zeta_tot")
            })
            .collect();
        assert!(params.len() >= 5, "{file}");
        let dists: Vec<Distribution> = params
            .iter()
            .map(|&i| {
                let v = space.parameters()[i].value;
                Distribution::from_tolerance(v, 0.3 * v, 3.0).unwrap()
            })
            .collect();
        let samples = draw(&dists, 300, 11, Sampling::Plain);
        let mut freqs: Vec<f64> = (0..400).map(|k| 1.0 + 79.0 * k as f64 / 399.0).collect();
        freqs.push(4.0 * 383.0 / 60.0);
        let fast = run(&space, &samples, &params, &freqs, Method::Modal, 2);
        let fast1 = run(&space, &samples, &params, &freqs, Method::Modal, 1);
        assert_eq!(fast, fast1, "{file}: bit-identical at 1 and 2 threads");
        let general = run(&space, &samples, &params, &freqs, Method::Auto, 2);
        let mut worst = 0.0f64;
        for (i, (a, b)) in fast.iter().zip(&general).enumerate() {
            match (a, b) {
                (Ok(a), Ok(b)) => {
                    let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    let err = a
                        .iter()
                        .zip(b)
                        .map(|(x, y)| (x - y).norm())
                        .fold(0.0, f64::max);
                    worst = worst.max(err / scale);
                    assert!(
                        err <= 1e-9 * scale,
                        "{file} design {i}: {err:e} of {scale:e}"
                    );
                }
                (Err(a), Err(b)) => assert_eq!(a, b, "{file} design {i}"),
                _ => panic!("{file} design {i}: {a:?} vs {b:?}"),
            }
        }
        eprintln!("{file}: worst {worst:e} of the design's largest |T|");
    }
}

/// Values the file cannot describe (a negative or huge mass, an area ratio ≤ 1, a damping
/// ratio ≥ 1) and values the kernel leaves to the file (a zero stiffness, which the file
/// allows): every design's result or error is the general path's, error text included.
#[test]
fn the_kernel_leaves_every_value_it_cannot_decide_to_the_file_s_validation() {
    let space = ParameterSpace::from_toml(&example("braun1980-hydraulic.toml")).unwrap();
    let ix = |p: &str| space.index(p).unwrap();
    let params = [
        ix("isolator.m_d"),
        ix("isolator.a_s"),
        ix("isolator.k_d"),
        ix("isolator.zeta_tot"),
    ];
    let base: Vec<f64> = params
        .iter()
        .map(|&i| space.parameters()[i].value)
        .collect();
    let mut samples = vec![base.clone(); 8];
    samples[1][0] = -1.0; // negative mass
    samples[2][0] = 1e12; // outside the physical range of a mass
    samples[3][1] = 8e-3; // A_s > A_p: area ratio below 1
    samples[4][2] = 0.0; // k_D = 0: allowed by the file, decided by it
    samples[5][3] = 1.0; // ζ_tot = 1: outside [0, 1)
    samples[6][1] = f64::NAN;
    samples[7][3] = 0.0; // undamped
    let freqs: Vec<f64> = (0..50).map(|k| 5.0 + k as f64).collect();
    let fast = run(&space, &samples, &params, &freqs, Method::Modal, 2);
    let general = run(&space, &samples, &params, &freqs, Method::Auto, 2);
    for (i, (a, b)) in fast.iter().zip(&general).enumerate() {
        match (a, b) {
            (Ok(a), Ok(b)) => {
                let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
                let err = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).norm())
                    .fold(0.0, f64::max);
                assert!(err <= 1e-9 * scale, "design {i}: {err:e} of {scale:e}");
            }
            (Err(a), Err(b)) => assert_eq!(a, b, "design {i}"),
            _ => panic!("design {i}: {a:?} vs {b:?}"),
        }
    }
    for i in [1, 2, 3, 5, 6] {
        assert!(fast[i].is_err(), "design {i} is not one the file describes");
    }
    assert!(fast[0].is_ok() && fast[4].is_ok() && fast[7].is_ok());
}

/// The kernel itself (not its fallback) accepts both Table 2 rigs: their stiff springs beside
/// the weak air spring are what the poles' Newton polish is for (without it the 0.6 Hz pole
/// was 6e-7 off and every design fell back to the general path).
#[test]
fn the_kernel_accepts_both_table_2_rigs() {
    use aris::frf::batch::{DenseSink, PoleResidue};
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        let space = ParameterSpace::from_toml(&example(file)).unwrap();
        let aris::config::Kind::Rig(r) = &space.base().kind else {
            panic!("{file} is a rig file")
        };
        let coords = space.base().linear.coordinates().to_vec();
        let mut sink = DenseSink::new(&coords, "f_r", "transmissibility");
        r.rig.build(&mut sink, &r.isolator).unwrap();
        assert!(sink.complete(), "{file}");
        let omega: Vec<f64> = (0..100)
            .map(|k| std::f64::consts::TAU * (1.0 + 0.8 * k as f64))
            .collect();
        let pr = PoleResidue::new(&sink, &omega);
        assert!(pr.is_ok(), "{file}: {:?}", pr.err());
    }
}

/// A sink holding the given symmetric M, C, K (n × n, row-major), input force vector `b` on
/// `f` and the output `y = d·z + a·z̈` named `y`, written through the builders' interface:
/// per pair i < j an element on z_i + z_j (value X_ij), per i one on z_i (the rest of X_ii).
fn sink_of<'a>(
    coords: &'a [String],
    mats: [&[f64]; 3],
    b: &[f64],
    d: &[f64],
    a: &[f64],
) -> aris::frf::batch::DenseSink<'a> {
    use aris::tangent::{ElementSink, Part};
    let n = coords.len();
    let mut s = aris::frf::batch::DenseSink::new(coords, "f", "y");
    for (which, x) in mats.iter().enumerate() {
        let part = |v| match which {
            0 => Part::Inertia(v),
            1 => Part::Damper(v),
            _ => Part::Spring(v),
        };
        for i in 0..n {
            let mut rest = x[i * n + i];
            for j in 0..n {
                if j != i {
                    rest -= x[i * n + j];
                }
                if j > i && x[i * n + j] != 0.0 {
                    s.element("e".into(), part(x[i * n + j]), vec![(i, 1.0), (j, 1.0)])
                        .unwrap();
                }
            }
            s.element("e".into(), part(rest), vec![(i, 1.0)]).unwrap();
        }
    }
    let comb = |v: &[f64]| v.iter().copied().enumerate().collect::<Vec<_>>();
    s.input("f", comb(b)).unwrap();
    s.output("y", "1", comb(d), vec![], comb(a)).unwrap();
    s
}

/// The reference: H(iω) = (d − ω² a)·Z(iω)⁻¹ b by nalgebra's dense complex LU.
fn direct(n: usize, mats: [&[f64]; 3], b: &[f64], d: &[f64], a: &[f64], w: f64) -> C64 {
    let [m, c, k] = mats;
    let z = nalgebra::DMatrix::<C64>::from_fn(n, n, |i, j| {
        C64::new(k[i * n + j] - w * w * m[i * n + j], w * c[i * n + j])
    });
    let rhs = nalgebra::DVector::<C64>::from_fn(n, |i, _| C64::new(b[i], 0.0));
    let x = z.lu().solve(&rhs).unwrap();
    (0..n).map(|i| x[i] * (d[i] - w * w * a[i])).sum()
}

/// Lightly damped conjugate pairs, a slow pole beside a 1e5 stiffer spring, and overdamped
/// (real) poles: the kernel's curve equals the direct solve over 400 frequencies to
/// CHECK_TOLERANCE of the largest |H| (measured: about 1e-13 to 1e-11), on forms with the
/// expected count of pairs and real poles.
#[test]
fn pairs_real_poles_and_slow_poles_equal_the_direct_solve() {
    use aris::frf::batch::{PoleResidue, CHECK_TOLERANCE};
    let coords: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let m = [1.0, 0.0, 0.0, 0.0, 2.0, 0.1, 0.0, 0.1, 3.0];
    let light = [0.02, -0.01, 0.0, -0.01, 0.03, -0.02, 0.0, -0.02, 0.05];
    // A weak ground spring (1 N/m) beside 1e5 N/m between a and b: a 0.1 Hz pole beside a
    // 60 Hz one. (At a 1e7 contrast the f64 reference itself is 5e-9 off: checked against
    // exact rational arithmetic, its error is ε·cond(Z); at 1e5 it is 6e-12.)
    let (ks, kw) = (1e5, 1.0);
    let stiff = [ks + kw, -ks, 0.0, -ks, ks + 50.0, -50.0, 0.0, -50.0, 250.0];
    let heavy = [400.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 300.0];
    let soft = [10.0, -5.0, 0.0, -5.0, 20.0, -5.0, 0.0, -5.0, 30.0];
    let b = [0.0, 1.0, 0.0];
    let (d, a) = ([1.0, 0.0, -1.0], [0.0, 0.0, 3.0]);
    let omega: Vec<f64> = (0..400)
        .map(|i| std::f64::consts::TAU * 10f64.powf(-2.0 + 5.0 * i as f64 / 399.0))
        .collect();
    // (C, K, expected (pairs, real poles))
    for (case, (c, k, expect)) in [
        (&light, &soft, (3, 0)),
        (&light, &stiff, (3, 0)),
        (&heavy, &soft, (1, 4)),
    ]
    .into_iter()
    .enumerate()
    {
        let mats = [&m[..], &c[..], &k[..]];
        let sink = sink_of(&coords, mats, &b, &d, &a);
        assert!(sink.complete());
        let pr = PoleResidue::new(&sink, &omega).unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert_eq!(pr.poles(), expect, "case {case}");
        let mut h = Vec::new();
        pr.eval_into(&omega, &mut h).unwrap();
        let want: Vec<C64> = omega
            .iter()
            .map(|&w| direct(3, mats, &b, &d, &a, w))
            .collect();
        let scale = want.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let err = h
            .iter()
            .zip(&want)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
        eprintln!("case {case}: {:e} of the largest |H|", err / scale);
        assert!(
            err <= CHECK_TOLERANCE * scale,
            "case {case}: {err:e} of {scale:e}"
        );
    }
}

/// What the kernel must refuse (an `Err`, so the general path answers): a massless
/// coordinate, a defective (critically damped) pole, a rigid-body mode, a structure that is
/// not the template's (no output written), more coordinates than the fixed-size kernel takes.
#[test]
fn the_kernel_refuses_what_it_cannot_trust() {
    use aris::frf::batch::{DenseSink, PoleResidue};
    let omega: Vec<f64> = (1..100).map(|i| 0.1 * i as f64).collect();
    let one = vec!["a".to_string()];
    let two: Vec<String> = vec!["a".into(), "b".into()];
    // M = 0 on coordinate b.
    let massless = sink_of(
        &two,
        [
            &[1.0, 0.0, 0.0, 0.0],
            &[0.1, 0.0, 0.0, 0.1],
            &[2.0, -1.0, -1.0, 2.0],
        ],
        &[1.0, 0.0],
        &[0.0, 1.0],
        &[0.0, 0.0],
    );
    assert!(PoleResidue::new(&massless, &omega).is_err());
    // m s² + 2 s + 1: the double pole −1 (defective).
    let critical = sink_of(&one, [&[1.0], &[2.0], &[1.0]], &[1.0], &[1.0], &[0.0]);
    assert!(PoleResidue::new(&critical, &omega).is_err());
    // Two free masses joined by a spring: a double (defective) pole at 0.
    let free = sink_of(
        &two,
        [&[1.0, 0.0, 0.0, 2.0], &[0.0; 4], &[3.0, -3.0, -3.0, 3.0]],
        &[1.0, 0.0],
        &[1.0, 0.0],
        &[0.0, 0.0],
    );
    assert!(PoleResidue::new(&free, &omega).is_err());
    // Nothing written: not the template's structure.
    let empty = DenseSink::new(&one, "f", "y");
    assert!(!empty.complete() && PoleResidue::new(&empty, &omega).is_err());
    let five: Vec<String> = (0..5).map(|i| format!("z{i}")).collect();
    let big = sink_of(
        &five,
        [&[0.0; 25], &[0.0; 25], &[0.0; 25]],
        &[1.0; 5],
        &[1.0; 5],
        &[0.0; 5],
    );
    assert!(!big.complete() && PoleResidue::new(&big, &omega).is_err());
}

/// The kernel itself (not its fallback) accepts nearly all random designs of both rigs (±5 %
/// at 3σ on every rig and isolator value): the test above could pass with every design sent
/// to the general path.
#[test]
fn the_kernel_accepts_random_designs_of_both_rigs() {
    use aris::frf::batch::{DenseSink, PoleResidue};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        let space = ParameterSpace::from_toml(&example(file)).unwrap();
        let aris::config::Kind::Rig(r) = &space.base().kind else {
            panic!("{file} is a rig file")
        };
        let coords = space.base().linear.coordinates().to_vec();
        let omega: Vec<f64> = (0..100)
            .map(|k| std::f64::consts::TAU * (1.0 + 0.8 * k as f64))
            .collect();
        let mut accepted = 0;
        for _ in 0..200 {
            let f: Vec<f64> = (0..64)
                .map(|_| 1.0 + 0.05 * (2.0 * rng.random::<f64>() - 1.0))
                .collect();
            let rig = r.rig.map(|_, v| v * f[0]);
            let keys = std::cell::Cell::new(1);
            let iso = r.isolator.map(|_, v| {
                let i = keys.get();
                keys.set(i + 1);
                v * f[i]
            });
            let mut sink = DenseSink::new(&coords, "f_r", "transmissibility");
            if rig.build(&mut sink, &iso).is_ok() && PoleResidue::new(&sink, &omega).is_ok() {
                accepted += 1;
            }
        }
        assert!(accepted >= 190, "{file}: {accepted} of 200");
    }
}

/// Newton's poles from the nominal design's (`PoleResidue::from_start`, the Monte Carlo
/// path of `band_responses`): on designs of both rigs at the benchmark's tolerances (±5 %
/// at 3σ on every rig and isolator value) nearly every design is accepted without the
/// eigensolver, and its curve equals the engine's direct solve over 200 frequencies to
/// CHECK_TOLERANCE of the largest |H| (the kernel itself checks only three), with the
/// eigensolver path's (`PoleResidue::new`) poles to 1e-9 relative (the slow air-spring pole
/// is only defined to ≈ 1e-10 by f64: its Z(λ) cancels).
#[test]
fn newton_from_the_nominal_poles_equals_the_eigensolver_path() {
    use aris::frf::batch::{DenseSink, PoleResidue, CHECK_TOLERANCE};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for file in ["braun1980-hydraulic.toml", "braun1980-mechanical.toml"] {
        let space = ParameterSpace::from_toml(&example(file)).unwrap();
        let aris::config::Kind::Rig(r) = &space.base().kind else {
            panic!("{file} is a rig file")
        };
        let coords = space.base().linear.coordinates().to_vec();
        let omega: Vec<f64> = (0..200)
            .map(|k| std::f64::consts::TAU * (1.0 + 0.4 * k as f64))
            .collect();
        let mut nominal = DenseSink::new(&coords, "f_r", "transmissibility");
        r.rig.build(&mut nominal, &r.isolator).unwrap();
        let pr0 = PoleResidue::new(&nominal, &[]).unwrap();
        let (start, vectors) = (pr0.upper_poles(), pr0.upper_vectors());
        assert_eq!(start.len(), coords.len(), "{file}: one pair per coordinate");
        let (mut accepted, mut worst, mut worst_slow) = (0, 0.0f64, 0.0f64);
        for _ in 0..200 {
            let f: Vec<f64> = (0..64)
                .map(|_| 1.0 + 0.05 * (2.0 * rng.random::<f64>() - 1.0))
                .collect();
            let rig = r.rig.map(|_, v| v * f[0]);
            let keys = std::cell::Cell::new(1);
            let iso = r.isolator.map(|_, v| {
                let i = keys.get();
                keys.set(i + 1);
                v * f[i]
            });
            let mut sink = DenseSink::new(&coords, "f_r", "transmissibility");
            if rig.build(&mut sink, &iso).is_err() {
                continue;
            }
            let Ok(fast) = PoleResidue::from_start(&sink, &omega, start, vectors) else {
                continue;
            };
            accepted += 1;
            let slow = PoleResidue::new(&sink, &omega).unwrap();
            let near = PoleResidue::near(&sink, &omega, start, vectors).unwrap();
            let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
            fast.eval_into(&omega, &mut a).unwrap();
            slow.eval_into(&omega, &mut b).unwrap();
            near.eval_into(&omega, &mut c).unwrap();
            assert_eq!(
                a, c,
                "{file}: `near` takes the Newton poles when they are accepted"
            );
            // The reference: the engine's direct solve of the same design's model.
            let model = rig.model(&iso).unwrap();
            let pair = (
                model.output_index("transmissibility").unwrap(),
                model.input_index("f_r").unwrap(),
            );
            let hz: Vec<f64> = omega.iter().map(|w| w / std::f64::consts::TAU).collect();
            let opts = aris::frf::FrfOptions {
                method: Method::Direct,
                ..Default::default()
            };
            let want = aris::frf::frequency_response_with(&model, &[pair], &hz, &opts)
                .unwrap()
                .channels
                .remove(0)
                .values;
            let scale = want.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let off = |h: &[C64]| {
                h.iter()
                    .zip(&want)
                    .map(|(x, y)| (x - y).norm())
                    .fold(0.0, f64::max)
                    / scale
            };
            let (e_fast, e_slow) = (off(&a), off(&b));
            worst = worst.max(e_fast);
            worst_slow = worst_slow.max(e_slow);
            assert!(
                e_fast <= CHECK_TOLERANCE,
                "{file}: Newton {e_fast:e}, eigensolver {e_slow:e} of the largest |H|"
            );
            for p in fast.upper_poles() {
                let q = slow
                    .upper_poles()
                    .iter()
                    .min_by(|x, y| (*x - p).norm().total_cmp(&(*y - p).norm()))
                    .unwrap();
                assert!(
                    (q - p).norm() <= 1e-9 * p.norm(),
                    "{file}: pole {p} against {q}"
                );
            }
        }
        eprintln!(
            "{file}: {accepted} of 200 by Newton, worst {worst:e} of the largest |H| against \
             the direct solve (the eigensolver path: {worst_slow:e})"
        );
        assert!(accepted >= 190, "{file}: {accepted} of 200");
    }
}

/// What Newton's path must refuse, so that `near` answers by the eigensolver (bit for bit
/// `PoleResidue::new`): starts of which two reach one pole (merged, or a pair of starts that
/// swapped onto one pole), starts for a design whose poles are real (overdamped: no upper
/// pole to converge to), a design far from the starts (the stiffness 100× the nominal's, its
/// poles 10× faster: two starts reach one pole), and starts that are not one upper pole per
/// coordinate.
#[test]
fn newton_from_the_nominal_poles_refuses_merged_real_and_far_poles() {
    use aris::frf::batch::PoleResidue;
    let coords: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let m = [1.0, 0.0, 0.0, 0.0, 2.0, 0.1, 0.0, 0.1, 3.0];
    let light = [0.02, -0.01, 0.0, -0.01, 0.03, -0.02, 0.0, -0.02, 0.05];
    let heavy = [400.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 300.0];
    let soft = [10.0, -5.0, 0.0, -5.0, 20.0, -5.0, 0.0, -5.0, 30.0];
    let stiff: Vec<f64> = soft.iter().map(|k| 100.0 * k).collect();
    let (b, d, a) = ([0.0, 1.0, 0.0], [1.0, 0.0, -1.0], [0.0, 0.0, 3.0]);
    let omega: Vec<f64> = (1..300).map(|i| 0.05 * i as f64).collect();
    let nominal = sink_of(&coords, [&m, &light, &soft], &b, &d, &a);
    let pr0 = PoleResidue::new(&nominal, &omega).unwrap();
    let (start, vectors) = (pr0.upper_poles().to_vec(), pr0.upper_vectors().to_vec());
    assert_eq!(start.len(), 3);
    // The nominal design from its own poles: accepted, the same curve.
    let own = PoleResidue::from_start(&nominal, &omega, &start, &vectors).unwrap();
    assert_eq!(own.poles(), (3, 0));
    let same = |x: &PoleResidue, y: &PoleResidue| {
        let (mut p, mut q) = (Vec::new(), Vec::new());
        x.eval_into(&omega, &mut p).unwrap();
        y.eval_into(&omega, &mut q).unwrap();
        p == q
    };
    // Two starts at one pole (merged), and the first two swapped onto the first one.
    let merged = [start[0], start[0] * 1.001, start[2]];
    let swapped = [start[0], start[0] * 0.999, start[1]];
    for s in [&merged, &swapped] {
        // (Without vectors: the starts' own null vectors.)
        let e = PoleResidue::from_start(&nominal, &omega, s, &[]).unwrap_err();
        assert!(e.to_string().contains("reached the pole"), "{e}");
        let near = PoleResidue::near(&nominal, &omega, s, &[]).unwrap();
        assert!(same(&near, &PoleResidue::new(&nominal, &omega).unwrap()));
    }
    // Overdamped: one pair and four real poles.
    let over = sink_of(&coords, [&m, &heavy, &soft], &b, &d, &a);
    assert!(PoleResidue::from_start(&over, &omega, &start, &vectors).is_err());
    let near = PoleResidue::near(&over, &omega, &start, &vectors).unwrap();
    assert_eq!(near.poles(), (1, 4));
    assert!(same(&near, &PoleResidue::new(&over, &omega).unwrap()));
    // Far: every pole 10× faster than its start. From the poles alone two starts reach one
    // pole: refused, and `near` is the eigensolver's path; with the start's vectors Newton
    // reaches all three (then they are the poles: the same curve as the eigensolver's).
    let far = sink_of(&coords, [&m, &light, &stiff], &b, &d, &a);
    let e = PoleResidue::from_start(&far, &omega, &start, &[]).unwrap_err();
    assert!(e.to_string().contains("reached the pole"), "{e}");
    let near = PoleResidue::near(&far, &omega, &start, &[]).unwrap();
    let schur = PoleResidue::new(&far, &omega).unwrap();
    assert_eq!(near.poles(), (3, 0));
    assert!(same(&near, &schur));
    if let Ok(f) = PoleResidue::from_start(&far, &omega, &start, &vectors) {
        let (mut p, mut q) = (Vec::new(), Vec::new());
        f.eval_into(&omega, &mut p).unwrap();
        schur.eval_into(&omega, &mut q).unwrap();
        let scale = q.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let err = p
            .iter()
            .zip(&q)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
        assert!(err <= 1e-11 * scale, "{err:e} of {scale:e}");
    }
    // Not one upper pole per coordinate.
    assert!(PoleResidue::from_start(&nominal, &omega, &start[..2], &[]).is_err());
    assert!(PoleResidue::from_start(&nominal, &omega, &start, &vectors[..2]).is_err());
    let lower: Vec<C64> = start.iter().map(|l| l.conj()).collect();
    assert!(PoleResidue::from_start(&nominal, &omega, &lower, &[]).is_err());
}
