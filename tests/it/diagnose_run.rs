//! `topo diagnose` end to end on bench data written by topo's own gas model at known effects: a withheld
//! reverse blow-by path is found, attributed and closed; the same engine without it shows no gap.
use std::path::PathBuf;
use topo::calibrate::synthetic::{write_bench, SyntheticNoise};
use topo::diagnose::run::{diagnose, DiagnoseOptions};
use topo::diagnose::Verdict;
use topo::pipeline::simulate::overlay::Overlay;

fn twin_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench/twin-dev/model")
}

/// Four load points at three speeds (1200 rpm 25 % and 100 %, 1600 rpm 100 %, 1800 rpm 110 %) of the
/// twin-dev model; two candidates that act differently (a physical path and a transducer offset).
fn run(truth: &Overlay, seed: u64) -> topo::diagnose::run::Diagnosis {
    let tmp = tempfile::tempdir().unwrap();
    let bench = tmp.path().join("bench");
    write_bench(
        &twin_model(),
        truth,
        &[0, 3, 5, 7],
        &SyntheticNoise::default(),
        seed,
        &bench,
    )
    .unwrap();
    let options = DiagnoseOptions {
        only: vec!["reverse_blowby".into(), "sensor_offset".into()],
        fold_iters: 60,
        ..DiagnoseOptions::default()
    };
    diagnose(&bench, &twin_model(), &options, None).unwrap()
}

#[test]
fn a_withheld_reverse_blowby_path_is_explained_and_closed() {
    let mut truth = Overlay::default();
    truth.set(
        &["simulate", "effects", "reverse_blowby", "area"],
        toml::Value::String("0.3 mm2".into()),
    );
    let d = run(&truth, 11);
    assert!(
        d.gap[1],
        "the 2nd-land residual must show the withheld path: {:?}",
        d.windows
    );
    let best = &d.candidates[0];
    assert_eq!(best.name, "reverse_blowby", "{:?}", d.candidates);
    assert!(
        best.closure[1].0 >= 0.7,
        "closure of the 2nd-land gap {:?}",
        best.closure[1]
    );
    match &d.verdict[1] {
        Verdict::Explained { best } => assert_eq!(d.candidates[*best].name, "reverse_blowby"),
        v => panic!("2nd land: {v:?} ({:?})", d.candidates),
    }
    // the fitted area comes back near the truth (0.3 mm2)
    let area = best
        .fitted
        .iter()
        .find(|(n, _)| n == "reverse_blowby_area")
        .map(|p| p.1)
        .unwrap();
    assert!((area - 0.3e-6).abs() < 0.1e-6, "fitted area {area} m2");
}

#[test]
fn the_same_engine_without_the_path_shows_no_gap() {
    let d = run(&Overlay::default(), 12);
    assert!(
        !d.gap[0] && !d.gap[1],
        "windows {:?}, blow-by z {:?}",
        d.windows,
        d.blowby_z
    );
    assert!(matches!(d.verdict[2], Verdict::NoGap), "{:?}", d.verdict);
}
