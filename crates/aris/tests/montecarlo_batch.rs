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
