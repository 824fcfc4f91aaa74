//! The simulator's readers of the characterisation tables (`topo::tables::readers`): tables written by the
//! pipeline on a small synthetic surface, read back through the `FlowFactors` / `ContactCurve` traits and
//! compared with the raw Parquet rows (read column by column, independently of the readers).
use crate::common;
use std::path::{Path, PathBuf};
use topo::physics::contact::ContactCurve;
use topo::physics::FlowFactors;
use topo::pipeline::characterise::{characterise_all, select_surfaces, CharacteriseSettings};
use topo::pipeline::ingest::{ingest_batch, Form, IngestSettings, LFilter};
use topo::tables::readers::{load_contact_curve, load_flow_factors, CONTACT_MODELS, FLOW_FACTOR_MODELS};
use topo::tables::{self, column_f64, column_str, read_parquet};

/// Ingest the shared 256² Gaussian sample and characterise its central 48² window (5 flow-factor levels,
/// 8 contact levels): a pipeline run of about a second in release.
pub fn pipeline_out(dir: &Path) -> PathBuf {
    let gauss = dir.join("gauss.npy");
    std::fs::copy(common::sample("synthetic/gauss_iso_256.npy"), &gauss).unwrap();
    std::fs::write(dir.join("gauss.json"), r#"{"dx_um": 1.0, "z_unit": "um"}"#).unwrap();
    let out = dir.join("out");
    let ingest = IngestSettings {
        form: Form::Plane,
        s_filter: None,
        l_filter: LFilter::None,
        ..Default::default()
    };
    let report = ingest_batch(&[gauss], &ingest, &out, &|_| {}).unwrap();
    assert_eq!(report.surfaces.len(), 1, "{:?}", report.failures);
    let toml = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines/characterise.toml"))
        .unwrap()
        .replace("max_points = 256", "max_points = 48")
        .replace("sliding_axis = \"y\"", "sliding_axis = \"x\"")
        .replace(
            "h_over_sigma = { from = 0.5, to = 6.0, levels = 15 }",
            "h_over_sigma = { from = 0.5, to = 4.5, levels = 5 }",
        )
        .replace(
            "h_over_sigma = { from = 0.25, to = 4.0, levels = 16 }",
            "h_over_sigma = { from = 0.25, to = 2.5, levels = 8 }",
        );
    let settings = CharacteriseSettings::from_toml_str(&toml).unwrap();
    assert_eq!(settings.flow.h_over_sigma.len(), 5, "the level override took");
    let inputs = select_surfaces(&out, &[]).unwrap();
    let r = characterise_all(&out, &inputs, false, &settings, &|_| {}).unwrap();
    assert_eq!(r.done, vec!["gauss".to_string()], "{:?}", r.failures);
    out
}

/// Rows of one surface × model of a table: the values of `cols` per row, sorted by the first column.
fn rows(path: &Path, model: &str, cols: &[&str]) -> Vec<Vec<f64>> {
    let b = read_parquet(path).unwrap();
    let ids = column_str(&b, "surface_id", path).unwrap();
    let models = column_str(&b, "model", path).unwrap();
    let c: Vec<Vec<f64>> = cols.iter().map(|n| column_f64(&b, n, path).unwrap()).collect();
    let mut out: Vec<Vec<f64>> = (0..ids.len())
        .filter(|&i| ids[i] == "gauss" && models[i] == model)
        .map(|i| c.iter().map(|v| v[i]).collect())
        .collect();
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

#[test]
fn readers_reproduce_the_table_rows_and_interpolate_continuously() {
    let dir = tempfile::tempdir().unwrap();
    let out = pipeline_out(dir.path());

    // Flow factors: both models, the six trait values at every tabulated H equal the file's row.
    let ff_cols = ["H", "phi_x", "phi_y", "phi_s_x", "phi_f", "phi_fs", "phi_fp"];
    for model in FLOW_FACTOR_MODELS {
        let t = load_flow_factors(&out, "gauss", model).unwrap();
        let rs = rows(&out.join("flow_factors.parquet"), model, &ff_cols);
        assert_eq!(rs.len(), 5, "{model}");
        let f = |h: f64| [t.phi_x(h), t.phi_y(h), t.phi_s(h), t.phi_f(h), t.phi_fs(h), t.phi_fp(h)];
        for r in &rs {
            let v = f(r[0]);
            for k in 0..6 {
                // 1e-12: PCHIP passes through its nodes exactly up to rounding
                assert!(
                    (v[k] - r[k + 1]).abs() <= 1e-12 * r[k + 1].abs().max(1.0),
                    "{model} {} at H = {}: reader {} vs row {}",
                    ff_cols[k + 1],
                    r[0],
                    v[k],
                    r[k + 1]
                );
            }
        }
        for w in rs.windows(2) {
            let (h0, h1) = (w[0][0], w[1][0]);
            for k in 0..6 {
                let (a, b) = (w[0][k + 1], w[1][k + 1]);
                // between monotone neighbours the monotone interpolant stays inside their range
                // (Fritsch & Carlson 1980); 1e-12 for rounding
                for s in 1..20 {
                    let v = f(h0 + (h1 - h0) * s as f64 / 20.0)[k];
                    assert!(
                        v >= a.min(b) - 1e-12 && v <= a.max(b) + 1e-12,
                        "{model} {} leaves [{a}, {b}] inside ({h0}, {h1}): {v}",
                        ff_cols[k + 1]
                    );
                }
                // continuity at the nodes: a step of 1e-9 in H changes the value by at most
                // 1e-9 × (the largest secant slope × 3, the PCHIP derivative bound) + rounding
                let slope = ((b - a) / (h1 - h0)).abs();
                for h in [h0, h1] {
                    let jump = (f(h + 1e-9)[k] - f(h - 1e-9)[k]).abs();
                    assert!(
                        jump <= 2e-9 * 3.0 * slope.max(1.0) + 1e-12,
                        "{model} {} jumps by {jump} at H = {h}",
                        ff_cols[k + 1]
                    );
                }
            }
        }
    }

    // Contact curves: the three methods; pressure and area ratio at every tabulated separation (rows with
    // p > 0) equal the file's row, and the curve is monotone and continuous between rows.
    let cc_cols = ["separation_um", "contact_pressure_Pa", "contact_area_ratio"];
    for model in CONTACT_MODELS {
        let c = load_contact_curve(&out, "gauss", model).unwrap();
        let rs: Vec<Vec<f64>> = rows(&out.join("contact_curves.parquet"), model, &cc_cols)
            .into_iter()
            .filter(|r| r[1] > 0.0)
            .collect();
        assert!(rs.len() >= 5, "{model}: {} loaded rows", rs.len());
        for r in &rs {
            let h = r[0] * 1e-6;
            // 1e-12: exp(ln p) and the Hermite node values round-trip to rounding
            assert!(
                common::rel(c.pressure(h), r[1]) < 1e-12,
                "{model} p at {h}: {} vs {}",
                c.pressure(h),
                r[1]
            );
            assert!((c.area_ratio(h) - r[2]).abs() < 1e-12, "{model} A at {h}");
        }
        for w in rs.windows(2) {
            let (h0, h1) = (w[0][0] * 1e-6, w[1][0] * 1e-6);
            let mut last = c.pressure(h0);
            for s in 1..=20 {
                let p = c.pressure(h0 + (h1 - h0) * s as f64 / 20.0);
                // strictly decreasing rows ⇒ the interpolant of ln p decreases (1e-12 rounding)
                assert!(p <= last * (1.0 + 1e-12), "{model}: p rises inside ({h0}, {h1})");
                last = p;
            }
            // continuity: ln p moves by at most 3 × the secant slope × the step (+ rounding)
            let slope = ((w[1][1].ln() - w[0][1].ln()) / (h1 - h0)).abs();
            let eps = 1e-6 * (h1 - h0);
            let jump = (c.pressure(h0 + eps).ln() - c.pressure(h0 - eps).ln()).abs();
            assert!(
                jump <= 2.0 * eps * 3.0 * slope + 1e-12,
                "{model}: ln p jumps by {jump} at {h0}"
            );
        }
    }
}

#[test]
fn readers_name_the_file_and_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    // No table yet: the error names the file.
    let e = load_flow_factors(dir.path(), "gauss", "numerical")
        .unwrap_err()
        .to_string();
    assert!(e.contains("flow_factors.parquet"), "{e}");
    let e = load_contact_curve(dir.path(), "gauss", "bem_elastic")
        .unwrap_err()
        .to_string();
    assert!(e.contains("contact_curves.parquet"), "{e}");

    // A table with one surface, written with the pipeline's schema.
    let row = |model: &str, h: f64| tables::characterise::FlowFactorRow {
        surface_id: "liner_a".into(),
        model: model.into(),
        h_over_sigma: h,
        phi_x: 0.5 + 0.1 * h,
        phi_y: 0.5 + 0.1 * h,
        phi_s_x: 0.3,
        phi_s_y: 0.3,
        phi_f: 1.2,
        phi_fs: 0.2,
        phi_fp: 0.8,
    };
    let ff = tables::characterise::flow_factors_batch(&[row("numerical", 1.0), row("numerical", 2.0)], "").unwrap();
    tables::write_parquet_atomic(&dir.path().join("flow_factors.parquet"), &ff).unwrap();
    let e = load_flow_factors(dir.path(), "liner_b", "numerical")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("liner_b") && e.contains("flow_factors.parquet") && e.contains("liner_a"),
        "{e}"
    );
    let e = load_flow_factors(dir.path(), "liner_a", "patir_cheng_fit")
        .unwrap_err()
        .to_string();
    assert!(e.contains("patir_cheng_fit") && e.contains("numerical"), "{e}");
    assert!(load_flow_factors(dir.path(), "liner_a", "numerical").is_ok());

    // A contact table whose pressure rises with separation is rejected naming the file and the rows.
    let c = |h: f64, p: f64| tables::characterise::ContactRow {
        surface_id: "liner_a".into(),
        model: "bem_elastic".into(),
        separation: h,
        h_over_sigma: h / 1e-6,
        contact_pressure: p,
        contact_area_ratio: 0.1,
    };
    let cc = tables::characterise::contact_curves_batch(&[c(1e-6, 1e6), c(2e-6, 2e6)], "").unwrap();
    tables::write_parquet_atomic(&dir.path().join("contact_curves.parquet"), &cc).unwrap();
    let e = load_contact_curve(dir.path(), "liner_a", "bem_elastic")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("contact_curves.parquet") && e.contains("not strictly decreasing"),
        "{e}"
    );
    let e = load_contact_curve(dir.path(), "liner_a", "greenwood_tripp")
        .unwrap_err()
        .to_string();
    assert!(e.contains("greenwood_tripp") && e.contains("bem_elastic"), "{e}");
}
