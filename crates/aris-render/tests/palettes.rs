//! Marker lines (antiresonances, tuning, resonances, rotor harmonics) never share a colour
//! with a curve, in every figure the report builds for the example models; and the report's
//! files are complete and rendered in memory.

use std::collections::HashSet;

use aris::config::Model;
use aris::report::{Plot, Report, ReportOptions};
use aris_render::plot::{FrfPlot, MarkerStyle, COLORS, MARKER_COLORS};

fn report(name: &str) -> Report {
    let path = format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let model = Model::from_toml(&src).unwrap();
    Report::build(
        &model,
        &ReportOptions {
            file: name.into(),
            source: Some(src),
        },
    )
    .unwrap()
}

#[test]
fn marker_palette_is_disjoint_from_the_curve_palette() {
    let curves: HashSet<_> = COLORS.iter().collect();
    assert!(MARKER_COLORS.iter().all(|m| !curves.contains(m)));
}

#[test]
fn no_marker_shares_a_colour_with_a_curve_in_any_report_figure() {
    for name in [
        "braun1980-hydraulic.toml",
        "braun1980-mechanical.toml",
        "two-frequency-hydraulic.toml",
        "two-dof-absorber.toml",
        "five-axis-system.toml",
    ] {
        let r = report(name);
        let mut checked = 0;
        for f in &r.figures {
            if let Plot::Frf(d) = &f.plot {
                let p = FrfPlot::of(d);
                let curve: HashSet<_> = (0..p.series.len()).map(|k| p.series_color(k)).collect();
                for m in &d.markers {
                    let c = MarkerStyle::of(m.kind).color;
                    assert!(
                        !curve.contains(&c),
                        "{name}/{}: marker {:?} has a curve's colour",
                        f.name,
                        m.kind
                    );
                }
                assert!(!d.markers.is_empty(), "{name}/{}: no markers", f.name);
                checked += 1;
            }
        }
        assert!(checked > 0, "{name}: no frequency-response figure");
    }
}

#[test]
fn report_files_are_built_in_memory() {
    let r = report("braun1980-hydraulic.toml");
    let files = aris_render::report_files(&r).unwrap();
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    for want in [
        "index.html",
        "summary.json",
        "transmissibility.png",
        "transmissibility.csv",
        "time_history.png",
        "time_history.csv",
        "spectrum.png",
        "spectrum.csv",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let png = &files.iter().find(|f| f.0 == "spectrum.png").unwrap().1;
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The page inlines the figures; the marker greys are drawn in the transmissibility plot.
    let html = String::from_utf8(
        files
            .iter()
            .find(|f| f.0 == "index.html")
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    let c = MarkerStyle::of(aris::report::MarkerKind::Antiresonance).color;
    assert!(html.contains(&format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)));
    assert!(!html.contains("#E67800"), "the old orange resonance marker");
}
