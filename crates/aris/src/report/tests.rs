//! Report values built without I/O, checked against the analyses they gather.

use super::*;

const HYD: &str = include_str!("../../../../examples/braun1980-hydraulic.toml");

fn build(src: &str) -> Report {
    let model = Model::from_toml(src).unwrap();
    Report::build(
        &model,
        &ReportOptions {
            file: "model.toml".into(),
            source: Some(src.into()),
        },
    )
    .unwrap()
}

#[test]
fn rig_report_is_the_tuning_and_isolation_of_the_model() {
    let model = Model::from_toml(HYD).unwrap();
    let r = build(HYD);
    let ReportKind::Rig(rig) = &r.kind else {
        panic!("a rig file gives a rig report")
    };
    // Same numbers as the analyses called directly (bitwise: the same computation).
    let t = &crate::tuning::tune(&model, None).unwrap()[0];
    assert_eq!(rig.tuning, TuningRow::of(t));
    assert_eq!(Some(rig.antiresonance_hz), t.model_hz());
    let at = crate::isolation::isolation(
        match &model.kind {
            Kind::Rig(rm) => &rm.rig,
            _ => unreachable!(),
        },
        &model.linear,
        &[rig.antiresonance_hz],
    )
    .unwrap()[0];
    assert_eq!(rig.at_antiresonance, at.into());
    // The paper's isolation at the antiresonance is near perfect (> 99 %).
    assert!(rig.at_antiresonance.isolation_efficiency > 0.99);
    assert_eq!(r.figures.len(), 3);
    assert_eq!(
        r.modes.modes.len(),
        crate::modes::modes(&model.linear).unwrap().modes.len()
    );
    // Assumed rows come from the file's comments; derived rows end the table.
    assert!(rig
        .parameters
        .iter()
        .any(|p| p.source == ParamSource::Assumed));
    assert_eq!(rig.parameters.last().unwrap().symbol, "k_tot");
    // Isolation case: the fuselage acceleration nearly vanishes at f_a.
    let Plot::Time(tf) = &r.figure("time_history").unwrap().plot else {
        panic!()
    };
    assert_eq!(tf.channels.len(), rig.isolation_case.len());
    assert!(tf.channels.iter().all(|c| c.samples.len() == tf.t.len()));
}

#[test]
fn report_without_the_source_shows_the_model_values() {
    let model = Model::from_toml(HYD).unwrap();
    let r = Report::build(&model, &ReportOptions::default()).unwrap();
    let ReportKind::Rig(rig) = &r.kind else {
        panic!()
    };
    assert!(rig
        .parameters
        .iter()
        .filter(|p| p.source != ParamSource::Derived("derived".into()))
        .all(|p| matches!(
            p.source,
            ParamSource::Model | ParamSource::Stage(_) | ParamSource::Derived(_)
        )));
    let m_r = rig.parameters.iter().find(|p| p.symbol == "M_R").unwrap();
    assert_eq!(m_r.value, ParamValue::Number(135.0));
}

#[test]
fn report_serialises_to_json() {
    let r = build(HYD);
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["kind"]["type"], "rig");
    assert_eq!(v["figures"][0]["name"], "transmissibility");
    assert_eq!(v["figures"][0]["plot"]["type"], "frf");
}

#[test]
fn clamped_system_is_refused() {
    let src = include_str!("../../../../examples/five-axis-system.toml");
    let fixed = src.replacen("[fuselage]", "[fuselage]\nfixed = true", 1);
    if let Ok(model) = Model::from_toml(&fixed) {
        let e = Report::build(&model, &ReportOptions::default()).unwrap_err();
        assert!(e.to_string().contains("free fuselage"), "{e}");
    }
}
