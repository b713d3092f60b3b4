//! `aris::time_run`, the time run every front-end shares, against independent references:
//! the isolation case against the paper's closed-form tuning (Eq. 5), the default span against
//! its hand-computed values, the channels' steady state against the frequency response.

use aris::config::{Model, Source};
use aris::frf::frequency_response;
use aris::time::{Excitation, Start, TimeOptions};
use aris::time_run::{channel_series, default_span, isolation_case_hz};
use aris::tuning::tune;

fn example(name: &str) -> Model {
    let path = format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    Model::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_isolation_case_is_the_tuned_antiresonance() {
    // Table 2's hydraulic rig: the lowest zero of the default (fuselage acceleration) path is
    // the isolator's antiresonance; with ζ_tot = 0.2 % it lies within 0.1 % of Eq. (5)'s
    // undamped value (NOTES.md: 27.14 Hz).
    let m = example("braun1980-hydraulic.toml");
    let f = isolation_case_hz(&m).unwrap();
    let eq5 = tune(&m, None).unwrap()[0].closed_form.exact_hz[0];
    assert!((f / eq5 - 1.0).abs() < 1e-3, "{f} vs Eq. 5 {eq5}");
    assert!((f - 27.14).abs() < 0.05, "{f}");
}

#[test]
fn a_path_without_antiresonance_has_no_isolation_case() {
    // A damped single-degree-of-freedom oscillator, driven and observed at its mass: the
    // receptance 1/(k − ω²m + iωc) has no finite zero, so there is no isolation case.
    let m = Model::from_toml(
        "[model]\ncoordinates = [\"z\"]\n\
         [[element]]\nname = \"m\"\nkind = \"mass\"\nvalue = 1.0\non = { z = 1.0 }\n\
         [[element]]\nname = \"k\"\nkind = \"spring\"\nvalue = 100.0\non = { z = 1.0 }\n\
         [[element]]\nname = \"c\"\nkind = \"damper\"\nvalue = 0.1\non = { z = 1.0 }\n\
         [[input]]\nname = \"f\"\non = { z = 1.0 }\n\
         [[output]]\nname = \"x\"\nquantity = \"displacement\"\non = { z = 1.0 }\n",
    )
    .unwrap();
    let e = isolation_case_hz(&m).unwrap_err().to_string();
    assert!(e.contains("f → x has no antiresonance"), "{e}");
}

#[test]
fn the_default_span_is_five_periods_at_sixty_four_steps_each() {
    // From the steady state: duration 5 / f_min, Δt = 1 / (64 f_max); given values are kept.
    let m = example("braun1980-hydraulic.toml");
    let exc = Excitation::rotor(0, 4, 383.0, &[1.0, 0.5], &[]).unwrap();
    let f1 = 4.0 * 383.0 / 60.0; // 4Ω, Hz
    let (d, dt) = default_span(&m, &exc, false, None, None).unwrap();
    assert!((d - 5.0 / f1).abs() < 1e-12 * d, "{d}");
    assert!((dt - 1.0 / (64.0 * 2.0 * f1)).abs() < 1e-12 * dt, "{dt}");
    assert_eq!(
        default_span(&m, &exc, true, Some(0.3), Some(1e-4)).unwrap(),
        (0.3, 1e-4)
    );
    // From rest: at least 5 periods, at most 60 s.
    let (d, _) = default_span(&m, &exc, true, None, None).unwrap();
    assert!(d >= 5.0 / f1 - 1e-12 && d <= 60.0, "{d}");
}

#[test]
fn the_channels_steady_state_is_the_frequency_response_times_the_scale() {
    let m = example("braun1980-hydraulic.toml");
    let f = 20.0;
    let exc = Excitation::single(0, f, 1000.0);
    let opts = TimeOptions {
        dt: 1.0 / (64.0 * f),
        duration: 5.0 / f,
        start: Start::SteadyState,
    };
    let chosen = m.time_channels();
    let (th, series) = channel_series(&m, &exc, &opts, chosen.clone()).unwrap();
    assert_eq!(series.len(), chosen.len());
    for s in &series {
        assert_eq!(s.samples.len(), th.t.len());
        match s.channel.source {
            Source::Input => {
                assert!((s.steady[0].norm() - 1000.0 * s.channel.scale).abs() < 1e-9);
            }
            Source::Output(o) => {
                let h = frequency_response(&m.linear, &[(o, 0)], &[f]).unwrap();
                let want = 1000.0 * h.channels[0].values[0].norm() * s.channel.scale.abs();
                let got = s.steady[0].norm();
                assert!(
                    (got - want).abs() <= 1e-9 * want.max(1e-300),
                    "{}: {got} vs {want}",
                    s.channel.name
                );
                // Started on the steady state, the samples stay within its amplitude.
                let peak = s.samples.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                assert!(peak <= got * (1.0 + 1e-6) + 1e-300, "{}", s.channel.name);
            }
        }
    }
}
