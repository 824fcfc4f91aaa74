//! `topo analyse`: OLS against closed forms and statsmodels, VIF against 1/(1 − r²), the table and report
//! on a synthetic summary, and the table read back by Python as an analyst would.
use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use topo::analyse::ols::{ols_with_intercept, standardise, vif};
use topo::analyse::{analyse, TrendRow};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng)
}

#[test]
fn ols_recovers_known_coefficients_from_noise_free_data() {
    // y = 2 + 3 x1 − 0.5 x2 + 0.25 x3 exactly: QR least squares must return the coefficients to rounding.
    let n = 12;
    let x1: Vec<f64> = (0..n).map(|i| 0.1 + 0.05 * i as f64).collect();
    let x2: Vec<f64> = (0..n).map(|i| ((i * 7) % 5) as f64 * 0.3 + 0.01 * i as f64).collect();
    let x3: Vec<f64> = (0..n).map(|i| (i as f64 * 0.9).sin()).collect();
    let y: Vec<f64> = (0..n).map(|i| 2.0 + 3.0 * x1[i] - 0.5 * x2[i] + 0.25 * x3[i]).collect();
    let fit = ols_with_intercept(&[("x1", &x1), ("x2", &x2), ("x3", &x3)], &y).unwrap();
    // Condition number of this design is O(10): 1e-12 is ~1e4 ulps of headroom.
    for (got, want) in fit.coef.iter().zip([2.0, 3.0, -0.5, 0.25]) {
        assert!((got - want).abs() < 1e-12, "coef {got} vs {want}");
    }
    assert!((fit.r2 - 1.0).abs() < 1e-14, "R² = {}", fit.r2);
    assert!(fit.sigma < 1e-13, "residual sd {}", fit.sigma);
    assert_eq!(fit.dof, n - 4);
}

#[test]
fn ols_standard_errors_match_closed_forms_and_sampling_spread() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 20;
    let x: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..0.6)).collect();
    let sigma = 0.05;
    let y: Vec<f64> = x.iter().map(|&xi| 0.9 + 1.7 * xi + sigma * normal(&mut rng)).collect();
    let fit = ols_with_intercept(&[("x", &x)], &y).unwrap();
    // Closed form of simple regression (Montgomery et al. §2.2-2.3): b = Sxy/Sxx, SE(b) = s/√Sxx,
    // SE(a) = s √(1/n + x̄²/Sxx), computed here by sums, independent of the QR path.
    let nf = n as f64;
    let xm = x.iter().sum::<f64>() / nf;
    let ym = y.iter().sum::<f64>() / nf;
    let sxx: f64 = x.iter().map(|v| (v - xm) * (v - xm)).sum();
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - xm) * (b - ym)).sum();
    let b = sxy / sxx;
    let a = ym - b * xm;
    let sse: f64 = x.iter().zip(&y).map(|(xi, yi)| (yi - a - b * xi).powi(2)).sum();
    let s = (sse / (nf - 2.0)).sqrt();
    // Sums and QR agree to rounding of O(n) terms: 1e-10 relative.
    assert!(((fit.coef[1] - b) / b).abs() < 1e-10);
    assert!(((fit.coef[0] - a) / a).abs() < 1e-10);
    assert!(((fit.se[1] - s / sxx.sqrt()) / fit.se[1]).abs() < 1e-10);
    assert!(((fit.se[0] - s * (1.0 / nf + xm * xm / sxx).sqrt()) / fit.se[0]).abs() < 1e-10);
    let r2 = 1.0 - sse / y.iter().map(|v| (v - ym) * (v - ym)).sum::<f64>();
    assert!((fit.r2 - r2).abs() < 1e-12);

    // Multiple fit: SE_j = √(s² [(XᵀX)⁻¹]_jj) with (XᵀX)⁻¹ from an explicit inverse of the normal matrix.
    let x2: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y2: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.8 * x[i] + 0.3 * x2[i] + sigma * normal(&mut rng))
        .collect();
    let fit2 = ols_with_intercept(&[("x", &x), ("x2", &x2)], &y2).unwrap();
    let xm = DMatrix::from_fn(n, 3, |i, j| [1.0, x[i], x2[i]][j]);
    let inv = (xm.transpose() * &xm).try_inverse().unwrap();
    let s2 = fit2.sigma * fit2.sigma;
    for j in 0..3 {
        let se = (s2 * inv[(j, j)]).sqrt();
        assert!(((fit2.se[j] - se) / se).abs() < 1e-9, "SE_{j}: {} vs {se}", fit2.se[j]);
    }

    // Sampling check of what SE means: over 4000 seeded replicates with known σ, the spread of the slope
    // estimates equals σ√[(XᵀX)⁻¹]_11 = σ/√Sxx. The SD of a 4000-sample SD is ~1.1 %: 4 % is > 3.5 sigma.
    let exact = sigma / sxx.sqrt();
    let reps = 4000;
    let mut slopes = Vec::with_capacity(reps);
    let mut covered = 0;
    for _ in 0..reps {
        let yr: Vec<f64> = x.iter().map(|&xi| 0.9 + 1.7 * xi + sigma * normal(&mut rng)).collect();
        let f = ols_with_intercept(&[("x", &x)], &yr).unwrap();
        if f.ci_low[1] <= 1.7 && 1.7 <= f.ci_high[1] {
            covered += 1;
        }
        slopes.push(f.coef[1]);
    }
    let m = slopes.iter().sum::<f64>() / reps as f64;
    let sd = (slopes.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (reps - 1) as f64).sqrt();
    assert!((sd / exact - 1.0).abs() < 0.04, "slope spread {sd} vs σ/√Sxx {exact}");
    // 95 % intervals cover the true slope 95 % of the time; binomial SD of the rate is 0.34 %: ±1.5 %.
    let rate = covered as f64 / reps as f64;
    assert!((rate - 0.95).abs() < 0.015, "coverage {rate}");
}

#[test]
fn vif_of_two_correlated_predictors_is_one_over_one_minus_r_squared() {
    // x2 = r·x1 + √(1−r²)·e with e exactly orthogonal to x1 (both centred, equal norm): sample correlation
    // is r by construction, and for two predictors VIF = 1/(1 − r²) (Montgomery et al. §9.4.1).
    let n = 15;
    let x1: Vec<f64> = (0..n).map(|i| i as f64 - 7.0).collect();
    let raw: Vec<f64> = (0..n).map(|i| ((i * i) % 7) as f64).collect();
    let c = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| x - m).collect::<Vec<_>>()
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let e0 = c(&raw);
    let proj = dot(&e0, &x1) / dot(&x1, &x1);
    let e: Vec<f64> = e0.iter().zip(&x1).map(|(a, b)| a - proj * b).collect();
    let scale = (dot(&x1, &x1) / dot(&e, &e)).sqrt();
    for r in [0.0, 0.5, 0.9, 0.99] {
        let x2: Vec<f64> = (0..n)
            .map(|i| r * x1[i] + (1.0 - r * r).sqrt() * scale * e[i] + 3.0)
            .collect();
        let v = vif(&[("x1", &x1), ("x2", &x2)]).unwrap();
        let want = 1.0 / (1.0 - r * r);
        // Exact construction: only rounding differs; 1e-10 relative even at VIF = 50.
        for got in v {
            assert!(((got - want) / want).abs() < 1e-10, "r = {r}: VIF {got} vs {want}");
        }
    }
}

fn close(got: f64, want: f64, what: &str) {
    // statsmodels (LAPACK pinv/QR) and topo (nalgebra QR) agree to rounding amplified by the design's
    // condition (VIF ~40): 1e-8 relative, absolute below 1e-8 for values that are zero in exact arithmetic.
    let tol = 1e-8 * want.abs().max(1e-8);
    assert!(
        (got - want).abs() <= tol,
        "{what}: topo {got:e}, statsmodels {want:e}, diff {:e}",
        got - want
    );
}

fn close_vec(got: &[f64], want: &serde_json::Value, what: &str) {
    let want: Vec<f64> = want.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(got.len(), want.len(), "{what}");
    for (j, (g, w)) in got.iter().zip(&want).enumerate() {
        close(*g, *w, &format!("{what}[{j}]"));
    }
}

#[test]
fn ols_and_vif_match_statsmodels() {
    // tests/fixtures/trends_statsmodels.json: made once by trends_statsmodels.py (statsmodels 0.15.0).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/trends_statsmodels.json");
    let fx: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let v = |x: &serde_json::Value| {
        x.as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let y = v(&fx["y"]);
    let names = ["Sa_um", "Sk_um", "Spk_um", "Svk_um"];
    let xs: Vec<Vec<f64>> = names.iter().map(|n| v(&fx["x"][n])).collect();
    let check = |fit: &topo::analyse::OlsFit, r: &serde_json::Value, what: &str| {
        close_vec(&fit.coef, &r["coef"], &format!("{what} coef"));
        close_vec(&fit.se, &r["se"], &format!("{what} se"));
        close_vec(&fit.t, &r["t"], &format!("{what} t"));
        close_vec(&fit.p, &r["p"], &format!("{what} p"));
        close_vec(&fit.ci_low, &r["ci_low"], &format!("{what} ci_low"));
        close_vec(&fit.ci_high, &r["ci_high"], &format!("{what} ci_high"));
        close(fit.r2, r["r2"].as_f64().unwrap(), &format!("{what} R²"));
        close(fit.adj_r2, r["adj_r2"].as_f64().unwrap(), &format!("{what} adj R²"));
        close(fit.f_p, r["f_p"].as_f64().unwrap(), &format!("{what} F p"));
        close(fit.sigma, r["sigma"].as_f64().unwrap(), &format!("{what} sigma"));
    };
    for (name, x) in names.iter().zip(&xs) {
        let fit = ols_with_intercept(&[(name, x)], &y).unwrap();
        check(&fit, &fx["single"][name], name);
    }
    let z: Vec<Vec<f64>> = xs.iter().map(|x| standardise(x).0).collect();
    let preds: Vec<(&str, &[f64])> = names.iter().zip(&z).map(|(n, z)| (*n, z.as_slice())).collect();
    let fit = ols_with_intercept(&preds, &y).unwrap();
    check(&fit, &fx["multiple"], "multiple");
    close_vec(&vif(&preds).unwrap(), &fx["multiple"]["vif"], "VIF");
}

// ---- end to end on a synthetic summary ----

const SURFACES: usize = 15;

/// Synthetic roughness of surface k (µm), correlated like honed liners.
fn rough(k: usize) -> [f64; 4] {
    let sa = 0.12 + 0.03 * k as f64;
    let sk = 2.5 * sa + 0.05 * ((k * 5 % 7) as f64 - 3.0);
    let spk = 0.05 + 0.4 * sa + 0.03 * ((k * 3 % 5) as f64 - 2.0);
    let svk = 0.4 + 2.0 * sa + 0.1 * ((k * 4 % 9) as f64 - 4.0);
    [sa, sk, spk, svk]
}

fn f64_field(name: &str, unit: &str) -> Field {
    Field::new(name, DataType::Float64, true)
        .with_metadata(HashMap::from([("topo:unit".to_string(), unit.to_string())]))
}

/// surfaces.parquet with the four parameters; summary.parquet without them (so the join is exercised):
/// 15 surfaces × load points 1..=3 × {2d, 3d}, plus load point 4 with only two surfaces (a degenerate fit).
/// fmep_bar_total = 0.3 + 0.1·lp + 1.5·Spk exactly; friction_power_W_total = 100 + 40·lp + 200·Spk + seeded
/// noise; h_min_um_top has one NaN.
fn write_synthetic(dir: &Path) {
    let ids: Vec<String> = (0..SURFACES).map(|k| format!("liner_{:02}", k + 1)).collect();
    let sfields = vec![
        Field::new("surface_id", DataType::Utf8, false),
        f64_field("Sa_um", "um"),
        f64_field("Sk_um", "um"),
        f64_field("Spk_um", "um"),
        f64_field("Svk_um", "um"),
        f64_field("Sq_um", "um"),
    ];
    let mut scols: Vec<ArrayRef> = vec![Arc::new(StringArray::from_iter_values(ids.iter().map(|s| s.as_str())))];
    for j in 0..4 {
        scols.push(Arc::new(Float64Array::from_iter_values(
            (0..SURFACES).map(|k| rough(k)[j]),
        )));
    }
    scols.push(Arc::new(Float64Array::from_iter_values(
        (0..SURFACES).map(|k| 1.25 * rough(k)[0]),
    )));
    let sb = RecordBatch::try_new(Arc::new(Schema::new(sfields)), scols).unwrap();
    topo::tables::write_parquet_atomic(&dir.join("surfaces.parquet"), &sb).unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut sid, mut lp, mut dy, mut fmep, mut fp, mut hmin, mut sq) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    for d in ["2d", "3d"] {
        for l in 1..=4_i64 {
            let n = if l == 4 { 2 } else { SURFACES };
            for (k, id) in ids.iter().enumerate().take(n) {
                let r = rough(k);
                sid.push(id.clone());
                lp.push(l);
                dy.push(d);
                let g = if d == "3d" { 1.1 } else { 1.0 };
                fmep.push(g * (0.3 + 0.1 * l as f64 + 1.5 * r[2]));
                fp.push(100.0 + 40.0 * l as f64 + 200.0 * r[2] + 2.0 * normal(&mut rng));
                hmin.push(if k == 3 && l == 1 {
                    f64::NAN
                } else {
                    1.0 - 0.8 * r[2] + 0.01 * normal(&mut rng)
                });
                sq.push(1.25 * r[0]);
            }
        }
    }
    let fields = vec![
        Field::new("surface_id", DataType::Utf8, false),
        Field::new("load_point", DataType::Int64, false),
        Field::new("dynamics", DataType::Utf8, false),
        f64_field("friction_power_W_total", "W"),
        f64_field("fmep_bar_total", "bar"),
        f64_field("h_min_um_top", "um"),
        f64_field("Sq_um", "um"), // a roughness column joined in: must not become an output
    ];
    let cols: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from_iter_values(sid.iter().map(|s| s.as_str()))),
        Arc::new(Int64Array::from(lp)),
        Arc::new(StringArray::from_iter_values(dy)),
        Arc::new(Float64Array::from(fp)),
        Arc::new(Float64Array::from(fmep)),
        Arc::new(Float64Array::from(hmin)),
        Arc::new(Float64Array::from(sq)),
    ];
    let b = RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).unwrap();
    topo::tables::write_parquet_atomic(&dir.join("summary.parquet"), &b).unwrap();
}

fn row<'a>(rows: &'a [TrendRow], out: &str, d: &str, lp: Option<i64>, set: &str, term: &str) -> &'a TrendRow {
    rows.iter()
        .find(|r| r.output == out && r.dynamics == d && r.load_point == lp && r.predictor_set == set && r.term == term)
        .unwrap_or_else(|| panic!("no row {out} {d} {lp:?} {set} {term}"))
}

#[test]
fn analyse_writes_trends_plots_and_report_for_a_synthetic_summary() {
    let dir = tempfile::tempdir().unwrap();
    write_synthetic(dir.path());
    let r = analyse(dir.path()).unwrap();
    let names: Vec<&str> = r.summary.outputs.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        ["friction_power_W_total", "fmep_bar_total", "h_min_um_top"],
        "Sq_um is not an output"
    );
    assert_eq!(r.summary.outputs[1].unit, "bar", "unit from topo:unit metadata");
    // Groups: per dynamics 4 load points + pooled.
    assert_eq!(r.summary.groups.len(), 10);
    let rows = &r.trends.rows;
    // fmep = 0.3 + 0.1 lp + 1.5 Spk exactly, so at a load point the Spk slope is 1.5 (bar/µm) and R² = 1.
    let s = row(rows, "fmep_bar_total", "2d", Some(2), "Spk_um", "Spk_um");
    assert!(
        (s.estimate - 1.5).abs() < 1e-12 && (s.r_squared - 1.0).abs() < 1e-12,
        "{s:?}"
    );
    assert_eq!(s.estimate_unit, "bar/um");
    let s = row(rows, "fmep_bar_total", "3d", Some(1), "Spk_um", "intercept");
    assert!(
        (s.estimate - 1.1 * 0.4).abs() < 1e-12,
        "3d intercept 1.1·(0.3 + 0.1): {}",
        s.estimate
    );
    // Multiple fit on z-scores: the Spk coefficient is 1.5·sd(Spk) and the others vanish.
    let m = row(rows, "fmep_bar_total", "2d", Some(3), "multiple_standardised", "Spk_um");
    assert!((m.estimate - 1.5 * m.predictor_sd).abs() < 1e-11, "{m:?}");
    assert!(m.vif > 1.0 && m.vif.is_finite());
    let m = row(rows, "fmep_bar_total", "2d", Some(3), "multiple_standardised", "Sa_um");
    assert!(m.estimate.abs() < 1e-11);
    // The noisy output: slope 200 W/µm inside its 95 % interval (a seeded draw; the interval is ±~25).
    let s = row(rows, "friction_power_W_total", "2d", Some(1), "Spk_um", "Spk_um");
    assert!(s.ci_low < 200.0 && 200.0 < s.ci_high, "{s:?}");
    assert!(s.p_value < 1e-6);
    // Pooled over load points 1..4 (47 rows): n counts every row of the dynamics model.
    let s = row(rows, "friction_power_W_total", "2d", None, "Sa_um", "Sa_um");
    assert_eq!(s.n, 3 * SURFACES + 2);
    // The NaN row of h_min is left out and counted.
    let s = row(rows, "h_min_um_top", "2d", Some(1), "Sk_um", "Sk_um");
    assert_eq!((s.n, s.n_dropped, s.status.as_str()), (SURFACES - 1, 1, "ok"));
    // Load point 4 has two surfaces: every fit there is an error row naming the cause.
    let bad: Vec<&TrendRow> = rows.iter().filter(|r| r.load_point == Some(4)).collect();
    assert_eq!(
        bad.len(),
        3 * 2 * 5,
        "one error row per output × dynamics × predictor set"
    );
    assert!(
        bad.iter()
            .all(|r| r.status == "error" && r.message.contains("need at least")),
        "{:?}",
        bad[0]
    );

    // The table on disk: row count and units in the metadata.
    let t = topo::tables::read_parquet(&r.trends_path).unwrap();
    assert_eq!(t.num_rows(), rows.len());
    let f = t.schema().field_with_name("residual_sd").unwrap().clone();
    assert!(f.metadata().contains_key("topo:unit"));
    assert_eq!(
        t.schema().metadata().get("topo:table").map(|s| s.as_str()),
        Some("trends")
    );

    // Plots: 2 dynamics × 3 outputs × 4 parameters, each with 4 panels (load point 4 failed) of fit + band.
    assert_eq!(r.plots.len(), 24);
    assert!(r.plot_warnings.is_empty(), "{:?}", r.plot_warnings);
    let svg = std::fs::read_to_string(dir.path().join(&r.plots[0].path)).unwrap();
    assert!(
        svg.contains("<polygon") && svg.contains("<polyline") && svg.contains("pooled"),
        "band, line, pooled panel"
    );
    // Every figure also as PNG next to the SVG, same name.
    for f in &r.plots {
        let png = f.png.as_ref().expect("PNG written");
        assert_eq!(png, &f.path.with_extension("png"));
        let bytes = std::fs::read(dir.path().join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", png.display());
    }

    // Report: every relative link resolves.
    let md = std::fs::read_to_string(&r.report_path).unwrap();
    assert!(md.contains("| 15 | liner_15 |"), "per-surface table");
    assert!(md.contains("Spk_um") && md.contains("VIF"));
    // Findings are computed: fmep = 0.3 + 0.1 lp + 1.5 Spk exactly, so it rises with Spk at all three
    // load points that can be fitted (R² = 1); Sa and the others follow Spk through their correlation.
    assert!(
        md.contains("**fmep_bar_total** rises with Spk at 3 of 4 load points (R² 1.00)"),
        "{}",
        md.lines()
            .find(|l| l.contains("**fmep_bar_total**"))
            .unwrap_or("no finding line")
    );
    // h_min falls with Spk (slope −0.8 µm/µm plus noise of 0.01 µm).
    assert!(md.contains("**h_min_um_top** falls with Spk"), "h_min finding");
    assert!(md.contains("![") && md.contains(".png)"), "figures embedded as PNG");
    let mut links = 0;
    for part in md.split("](").skip(1) {
        let link = &part[..part.find(')').unwrap()];
        assert!(dir.path().join(link).exists(), "report link {link} resolves");
        links += 1;
    }
    assert!(links >= 24, "{links} links");
}

#[test]
fn analyse_cli_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_topo"))
        .args(["analyse", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "no summary: fatal");
    assert!(String::from_utf8_lossy(&o.stderr).contains("summary.parquet"));
    write_synthetic(dir.path());
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_topo"))
        .args(["analyse", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    // Load point 4's fits fail: partial success is exit code 1, the causes on stderr.
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("load point 4"));
    assert!(dir.path().join("trends.parquet").exists() && dir.path().join("report.md").exists());
}

/// Arrow type of a trends column as polars names it (`str(dtype)`), for the comparison with what polars read.
fn polars_dtype(t: &DataType) -> String {
    match t {
        DataType::Utf8 => "String".into(),
        DataType::Int64 => "Int64".into(),
        DataType::UInt32 => "UInt32".into(),
        DataType::Boolean => "Boolean".into(),
        DataType::Float64 => "Float64".into(),
        other => format!("{other:?} (no polars name here)"),
    }
}

/// What polars and pyarrow read from the synthetic summary's trends.parquet (tests/fixtures/README.md).
fn trends_readback_fixture() -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/trends_readback_polars.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The same facts as `trends_readback.py` prints, read from `path` with arrow-rs.
fn trends_facts(path: &Path) -> serde_json::Value {
    let t = topo::tables::read_parquet(path).unwrap();
    let s = |n: &str| topo::tables::column_str(&t, n, path).unwrap();
    let (status, term, group, output, dynamics, set, unit) = (
        s("status"),
        s("term"),
        s("group"),
        s("output"),
        s("dynamics"),
        s("predictor_set"),
        s("estimate_unit"),
    );
    let estimate = topo::tables::column_f64(&t, "estimate", path).unwrap();
    let ok = (0..t.num_rows()).filter(|&i| status[i] == "ok" && term[i] != "intercept");
    let ok_slopes = ok.clone().count();
    let k: Vec<usize> = ok
        .filter(|&i| output[i] == "fmep_bar_total" && dynamics[i] == "2d" && group[i] == "2" && set[i] == "Spk_um")
        .collect();
    assert_eq!(k.len(), 1);
    let lp = t.column_by_name("load_point").unwrap();
    let pooled: Vec<usize> = (0..t.num_rows()).filter(|&i| group[i] == "pooled").collect();
    let schema = t.schema();
    serde_json::json!({
        "height": t.num_rows(),
        "ok_slopes": ok_slopes,
        "dtypes": schema.fields().iter().map(|f| (f.name().clone(), polars_dtype(f.data_type()).into()))
            .collect::<serde_json::Map<String, serde_json::Value>>(),
        "units": schema.fields().iter().filter_map(|f| f.metadata().get("topo:unit").map(|u| (f.name().clone(), u.clone().into())))
            .collect::<serde_json::Map<String, serde_json::Value>>(),
        "table": schema.metadata().get("topo:table").cloned().unwrap_or_default(),
        "pooled_rows": pooled.len(),
        "pooled_null_load_point": pooled.iter().filter(|&&i| lp.is_null(i)).count(),
        "fmep_Spk_lp2": {"estimate": estimate[k[0]], "estimate_unit": unit[k[0]]},
    })
}

/// `want` (what a peer read) against `got` (arrow-rs on the fresh file), key by key; the peer's
/// `read_by` is provenance, not data. Floats to 1e-12 relative (one JSON round trip).
fn assert_same_facts(got: &serde_json::Value, want: &serde_json::Value, what: &str) {
    let want = want.as_object().unwrap();
    for (k, w) in want.iter().filter(|(k, _)| *k != "read_by") {
        let g = &got[k];
        match (g.as_f64(), w.as_f64()) {
            (Some(a), Some(b)) if !(g.is_u64() && w.is_u64()) => {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-300), "{what}: {k}: {a} vs {b}")
            }
            _ if g.is_object() && w.is_object() && k == "fmep_Spk_lp2" => assert_same_facts(g, w, what),
            _ => assert_eq!(g, w, "{what}: {k}"),
        }
    }
    assert_eq!(
        got.as_object().unwrap().len(),
        want.len() - usize::from(want.contains_key("read_by")),
        "{what}: the same facts"
    );
}

#[test]
fn trends_table_has_the_schema_and_values_polars_read() {
    // tests/fixtures/trends_readback_polars.json is what polars and pyarrow read (trends_readback.py) from
    // the trends.parquet of this synthetic summary: column dtypes, units, row counts and the Spk slope of
    // FMEP (1.5 bar/um by construction). The file written today must carry the same, read by arrow-rs.
    let dir = tempfile::tempdir().unwrap();
    write_synthetic(dir.path());
    let r = analyse(dir.path()).unwrap();
    assert_same_facts(
        &trends_facts(&r.trends_path),
        &trends_readback_fixture(),
        "trends.parquet vs polars",
    );
}

/// The interpreter named by `TOPO_PEER_PYTHON` (a Python with polars and pyarrow); a clear failure when the
/// variable is unset or does not run, for the ignored peer tests that need it.
pub(crate) fn peer_python() -> std::path::PathBuf {
    let p = std::env::var_os("TOPO_PEER_PYTHON").unwrap_or_else(|| {
        panic!("set TOPO_PEER_PYTHON to a Python interpreter with polars and pyarrow (e.g. python3 -m venv v && v/bin/pip install polars pyarrow; TOPO_PEER_PYTHON=v/bin/python)")
    });
    let p = std::path::PathBuf::from(p);
    let o = std::process::Command::new(&p)
        .args(["-c", "import polars, pyarrow"])
        .output()
        .unwrap_or_else(|e| panic!("TOPO_PEER_PYTHON={}: {e}", p.display()));
    assert!(
        o.status.success(),
        "TOPO_PEER_PYTHON={} cannot import polars and pyarrow: {}",
        p.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    p
}

#[test]
#[ignore = "needs a Python with polars and pyarrow: TOPO_PEER_PYTHON=/path/to/python cargo test --release --test it analyse::trends_table_reads_back -- --ignored"]
fn trends_table_reads_back_in_python_as_an_analyst_would() {
    let python = peer_python();
    let dir = tempfile::tempdir().unwrap();
    write_synthetic(dir.path());
    let r = analyse(dir.path()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/trends_readback.py");
    let o = std::process::Command::new(python)
        .arg(script)
        .arg(&r.trends_path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "python failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{stdout}");
    let peer: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // What the peer reads today is what arrow-rs reads and what the committed fixture says (else the
    // fixture is stale: the peer's JSON above replaces it, after review).
    assert_same_facts(&trends_facts(&r.trends_path), &peer, "arrow-rs vs polars today");
    let fixture = trends_readback_fixture();
    let strip = |v: &serde_json::Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().remove("read_by");
        v
    };
    assert_eq!(strip(&peer), strip(&fixture), "stale fixture; the peer read:\n{stdout}");
}

// ---- cases that are not periodic, bookkeeping columns ----

fn fixture_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/summary_15_liners.parquet")
}

/// The cases of the variant below that did not end periodic: one surface at load point 1 (the report's
/// reference load point), four at load point 3, every surface at load point 8.
fn not_periodic_in_variant(surface: &str, lp: i64) -> bool {
    (lp == 1 && surface == "liner_07")
        || (lp == 3 && ["liner_02", "liner_05", "liner_09", "liner_14"].contains(&surface))
        || lp == 8
}

/// The real summary (tests/fixtures/summary_15_liners.parquet) with its `periodic` column replaced by
/// [`not_periodic_in_variant`], written as `dir/summary.parquet`; returns the batch written.
fn write_periodic_variant(dir: &Path) -> RecordBatch {
    let path = fixture_path();
    let b = topo::tables::read_parquet(&path).unwrap();
    let ids = topo::tables::column_str(&b, "surface_id", &path).unwrap();
    let lp = b
        .column_by_name("load_point")
        .unwrap()
        .as_any()
        .downcast_ref::<Int64Array>()
        .unwrap()
        .values()
        .to_vec();
    let idx = b.schema().index_of("periodic").unwrap();
    let mut cols = b.columns().to_vec();
    cols[idx] = Arc::new(Float64Array::from_iter_values((0..b.num_rows()).map(|r| {
        if not_periodic_in_variant(&ids[r], lp[r]) {
            0.0
        } else {
            1.0
        }
    })));
    let nb = RecordBatch::try_new(b.schema(), cols).unwrap();
    topo::tables::write_parquet_atomic(&dir.join("summary.parquet"), &nb).unwrap();
    nb
}

/// Slope of y on x by the closed form b = Sxy/Sxx (sums, not the QR of topo::analyse) over `rows`.
fn slope_by_sums(x: &[f64], y: &[f64], rows: &[usize]) -> f64 {
    let n = rows.len() as f64;
    let xm = rows.iter().map(|&r| x[r]).sum::<f64>() / n;
    let ym = rows.iter().map(|&r| y[r]).sum::<f64>() / n;
    let sxy: f64 = rows.iter().map(|&r| (x[r] - xm) * (y[r] - ym)).sum();
    let sxx: f64 = rows.iter().map(|&r| (x[r] - xm).powi(2)).sum();
    sxy / sxx
}

#[test]
fn analyse_fits_physical_outputs_of_periodic_cases_only() {
    let dir = tempfile::tempdir().unwrap();
    let b = write_periodic_variant(dir.path());
    let path = dir.path().join("summary.parquet");
    let ids = topo::tables::column_str(&b, "surface_id", &path).unwrap();
    let lp: Vec<i64> = b
        .column_by_name("load_point")
        .unwrap()
        .as_any()
        .downcast_ref::<Int64Array>()
        .unwrap()
        .values()
        .to_vec();
    let r = analyse(dir.path()).unwrap();

    // The outputs are the physical ones, named here by hand from the summary's schema: pack totals, per
    // ring (top, second, oil) friction power, FMEP, smallest film, asperity share, wear rate, lift; liner
    // wear, oil consumption per component, blow-by, 2nd-land pressure. Bookkeeping is read, never fitted.
    let mut want: Vec<String> = vec!["friction_power_W_total".into(), "fmep_bar_total".into()];
    for ring in ["top", "second", "oil"] {
        for f in [
            "friction_power_W",
            "fmep_bar",
            "h_min_um",
            "asperity_share",
            "wear_rate_um_h",
            "max_lift",
        ] {
            want.push(format!("{f}_{ring}"));
        }
    }
    for o in [
        "wear_rate_um_h_liner",
        "wear_volume_mm3_h_liner",
        "oil_consumption_g_h_evaporation",
        "oil_consumption_g_h_throw_off",
        "oil_consumption_g_h_blow_up",
        "oil_consumption_g_h_total",
        "blowby_l_min",
        "p2_peak_bar",
        "p2_rms_bar",
    ] {
        want.push(o.into());
    }
    let mut got: Vec<String> = r.summary.outputs.iter().map(|o| o.name.clone()).collect();
    got.sort();
    want.sort();
    assert_eq!(got, want, "the physical outputs, no more, no less");
    let mut book = r.summary.not_analysed.clone();
    book.sort();
    assert_eq!(book, ["cycles", "mean_newton_iterations", "oil_balance", "periodic"]);
    assert!(
        r.trends.rows.iter().all(|t| !book.contains(&t.output)),
        "no bookkeeping column is regressed"
    );

    // Load point 3: 11 of 15 rows fitted. The Spk slope of FMEP equals the closed form on those 11 rows and
    // differs from the one on all 15 (so the exclusion is what the fit saw).
    let x = topo::tables::column_f64(&b, "Spk_um", &path).unwrap();
    let y = topo::tables::column_f64(&b, "fmep_bar_total", &path).unwrap();
    let at3: Vec<usize> = (0..ids.len()).filter(|&i| lp[i] == 3).collect();
    let periodic3: Vec<usize> = at3
        .iter()
        .copied()
        .filter(|&i| !not_periodic_in_variant(&ids[i], 3))
        .collect();
    assert_eq!((at3.len(), periodic3.len()), (15, 11));
    let (b_per, b_all) = (slope_by_sums(&x, &y, &periodic3), slope_by_sums(&x, &y, &at3));
    let t = row(&r.trends.rows, "fmep_bar_total", "2d", Some(3), "Spk_um", "Spk_um");
    assert_eq!((t.n, t.n_excluded_not_periodic, t.n_not_periodic_in_fit), (11, 4, 0));
    // Sums and QR agree to rounding of O(n) terms: 1e-10 relative.
    assert!(
        ((t.estimate - b_per) / b_per).abs() < 1e-10,
        "{} vs {b_per}",
        t.estimate
    );
    assert!(
        ((b_all - b_per) / b_per).abs() > 1e-3,
        "the variant must move the slope: {b_all} vs {b_per}"
    );
    assert!(t.message.contains("4 rows not periodic left out"), "{}", t.message);
    // Load point 8: every case not periodic, so no fit, and the error row says why and what to do.
    let at8: Vec<&TrendRow> = r.trends.rows.iter().filter(|t| t.load_point == Some(8)).collect();
    assert_eq!(at8.len(), want.len() * 5, "one error row per output × predictor set");
    assert!(at8.iter().all(|t| t.status == "error"
        && t.n == 0
        && t.n_excluded_not_periodic == 15
        && t.message.contains("--include-non-periodic")));
    // Pooled: 105 − 1 − 4 − 15.
    let t = row(&r.trends.rows, "blowby_l_min", "2d", None, "Sa_um", "Sa_um");
    assert_eq!((t.n, t.n_excluded_not_periodic), (85, 20));

    // trends.parquet carries the count per row (arrow-rs reads it back).
    let tb = topo::tables::read_parquet(&r.trends_path).unwrap();
    let col = |name: &str| -> Vec<u32> {
        tb.column_by_name(name)
            .unwrap_or_else(|| panic!("trends.parquet has no {name}"))
            .as_any()
            .downcast_ref::<arrow_array::UInt32Array>()
            .unwrap()
            .values()
            .to_vec()
    };
    let excluded = col("n_excluded_not_periodic");
    let in_fit = col("n_not_periodic_in_fit");
    let groups = topo::tables::column_str(&tb, "group", &r.trends_path).unwrap();
    for (k, g) in groups.iter().enumerate() {
        let want = match g.as_str() {
            "1" => 1,
            "3" => 4,
            "8" => 15,
            "pooled" => 20,
            _ => 0,
        };
        assert_eq!((excluded[k], in_fit[k]), (want, 0), "group {g}");
    }
    assert!(tb
        .schema()
        .metadata()
        .get("topo:non_periodic_rows")
        .is_some_and(|m| m.contains("left out")));

    // report.md: the count per load point, the excluded surface marked in the per-surface table.
    let md = std::fs::read_to_string(&r.report_path).unwrap();
    for line in [
        "| 1 | 15 | 1 | 1 | 14 |",
        "| 3 | 15 | 4 | 4 | 11 |",
        "| 5 | 15 | 0 | 0 | 15 |",
        "| 8 | 15 | 15 | 15 | 0 |",
    ] {
        assert!(md.contains(line), "report lacks `{line}`");
    }
    assert!(md.contains("**20 of 105 cases did not end periodic**"));
    let liner7 = md
        .lines()
        .find(|l| l.contains("| liner_07 |"))
        .expect("liner_07 in the table");
    assert!(liner7.ends_with("| no (not fitted) |"), "{liner7}");
    assert!(md.contains("Not analysed") && md.contains("`mean_newton_iterations`"));

    // --include-non-periodic: every row fitted, the non-periodic ones counted as in the fit.
    let opts = topo::analyse::AnalyseOptions {
        include_non_periodic: true,
    };
    let s = topo::analyse::read_summary_with(&path, &dir.path().join("surfaces.parquet"), &opts).unwrap();
    let tr = topo::analyse::compute_trends(&s);
    let t = row(&tr.rows, "fmep_bar_total", "2d", Some(3), "Spk_um", "Spk_um");
    assert_eq!((t.n, t.n_excluded_not_periodic, t.n_not_periodic_in_fit), (15, 0, 4));
    assert!(
        ((t.estimate - b_all) / b_all).abs() < 1e-10,
        "{} vs {b_all}",
        t.estimate
    );
    let t = row(&tr.rows, "fmep_bar_total", "2d", Some(8), "Spk_um", "Spk_um");
    assert_eq!((t.status.as_str(), t.n, t.n_not_periodic_in_fit), ("ok", 15, 15));
    let md = topo::analyse::report::render_report(&s, &tr, &[], dir.path());
    assert!(md.contains("| 3 | 15 | 4 | 4 | 15 |") && md.contains("`--include-non-periodic`"));
}

// ---- the polars reader on a real summary ----

#[test]
fn polars_reader_reads_a_real_summary_like_arrow_rs() {
    // A summary.parquet written by `topo run` (tests/fixtures/README.md). polars reads it for the analysis;
    // arrow-rs (topo::tables, the writer's library) is an independent reader of the same file: every output
    // and predictor value must agree bit for bit, and units must be the `topo:unit` metadata.
    let path = fixture_path();
    // Every row, periodic or not, so that the groups below are the table's; the summary has the roughness
    // columns, so the (absent) surfaces table is never opened.
    let opts = topo::analyse::AnalyseOptions {
        include_non_periodic: true,
    };
    let absent = tempfile::tempdir().unwrap();
    let s = topo::analyse::read_summary_with(&path, &absent.path().join("surfaces.parquet"), &opts).unwrap();
    let b = topo::tables::read_parquet(&path).unwrap();
    assert_eq!(s.surface_id.len(), 105, "15 surfaces × 7 load points");
    assert_eq!(s.surface_id.len(), b.num_rows());
    let ids = topo::tables::column_str(&b, "surface_id", &path).unwrap();
    assert_eq!(s.surface_id, ids);
    let lp = b
        .column_by_name("load_point")
        .unwrap()
        .as_any()
        .downcast_ref::<Int64Array>()
        .unwrap();
    assert_eq!(s.load_point, lp.values().to_vec());
    let arrow_f64 = |name: &str| -> Vec<f64> {
        let a = b
            .column_by_name(name)
            .unwrap()
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap();
        a.iter().map(|v| v.unwrap_or(f64::NAN)).collect()
    };
    for c in s.outputs.iter().chain(&s.predictors).chain(&s.conditions) {
        let want = arrow_f64(&c.name);
        assert!(
            c.values.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
            "column {} differs between polars and arrow-rs",
            c.name
        );
        let unit = b
            .schema()
            .field_with_name(&c.name)
            .unwrap()
            .metadata()
            .get("topo:unit")
            .cloned();
        assert_eq!(Some(&c.unit), unit.as_ref(), "unit of {}", c.name);
    }
    // Load-point descriptors and solver diagnostics are not outputs; the thesis' outputs are.
    let names: Vec<&str> = s.outputs.iter().map(|o| o.name.as_str()).collect();
    for not in [
        "speed_rpm",
        "load_pct",
        "p_cyl_peak_bar",
        "mean_newton_iterations",
        "oil_balance",
        "Sa_um",
    ] {
        assert!(!names.contains(&not), "{not} is not an output");
    }
    for out in [
        "fmep_bar_total",
        "wear_rate_um_h_liner",
        "oil_consumption_g_h_total",
        "blowby_l_min",
    ] {
        assert!(names.contains(&out), "{out} is an output");
    }
    // Groups (polars group_by_stable): 7 load points of 15 surfaces each, then the pooled group of all 105.
    let sizes: Vec<(Option<i64>, usize)> = s.groups.iter().map(|g| (g.load_point, g.rows.len())).collect();
    let want: Vec<(Option<i64>, usize)> = [1, 2, 3, 4, 5, 7, 8]
        .iter()
        .map(|&l| (Some(l), 15))
        .chain([(None, 105)])
        .collect();
    assert_eq!(sizes, want);
    for g in &s.groups {
        assert!(g
            .rows
            .iter()
            .all(|&r| g.load_point.is_none_or(|l| s.load_point[r] == l)));
    }
    // The periodic flags as polars read them, against arrow-rs: rows with periodic = 0 per group.
    let per = arrow_f64("periodic");
    for g in &s.groups {
        let want: Vec<usize> = g.rows.iter().copied().filter(|&r| per[r] == 0.0).collect();
        assert_eq!(g.not_periodic, want, "load point {:?}", g.load_point);
    }
    let n_not = per.iter().filter(|&&p| p == 0.0).count();
    println!("summary_15_liners.parquet: {n_not} of {} rows not periodic", per.len());
    assert_eq!(
        s.condition_label(&s.groups[0]),
        "1200 rpm, 25 % load",
        "thesis table 4.1, load point 1"
    );
}
