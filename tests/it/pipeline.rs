//! Tests of the ingest stage as a whole: batch behaviour, the surfaces table, atomic writes, settings.
use crate::common;
use arrow_array::{Array, Float64Array, StringArray};
use std::path::PathBuf;
use topo::pipeline::ingest::{collect_inputs, ingest_batch, Form, IngestSettings, LFilter};
use topo::tables;

fn settings_plane() -> IngestSettings {
    IngestSettings {
        form: Form::Plane,
        s_filter: None,
        l_filter: LFilter::None,
        ..Default::default()
    }
}

#[test]
fn batch_reports_failures_and_finishes_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    // A good file, a corrupt file with a supported extension, and a truncated copy of a real scan.
    let good = common::sample("sdf-1.sdf");
    let corrupt = dir.path().join("corrupt.sur");
    std::fs::write(&corrupt, b"this is not a Digital Surf file").unwrap();
    let truncated = dir.path().join("truncated.plu");
    let plu = std::fs::read(common::sample("plu-1.plu")).unwrap();
    std::fs::write(&truncated, &plu[..plu.len() / 2]).unwrap();
    let out = dir.path().join("out");
    let files = vec![good.clone(), corrupt.clone(), truncated.clone()];
    let report = ingest_batch(&files, &settings_plane(), &out, &|_| {}).unwrap();
    assert_eq!(
        report.surfaces.len(),
        1,
        "the good file is ingested: {:?}",
        report.failures
    );
    assert_eq!(report.failures.len(), 2);
    for (path, msg) in &report.failures {
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(msg.contains(name), "error names the file: {msg}");
    }
    assert!(out.join("surfaces.parquet").exists());
    assert!(out.join("heights").join("sdf-1.npy").exists());
    // No temp files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn surfaces_table_round_trips_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let files = vec![
        common::sample("sdf-1.sdf"),
        common::sample("metropro-1_derived_iso1.sdf"),
    ];
    let report = ingest_batch(&files, &settings_plane(), dir.path(), &|_| {}).unwrap();
    assert!(report.failures.is_empty(), "{:?}", report.failures);
    let batch = tables::read_parquet(&dir.path().join("surfaces.parquet")).unwrap();
    assert_eq!(batch.num_rows(), 2);
    let schema = batch.schema();
    assert_eq!(
        schema.metadata().get("topo:table").map(String::as_str),
        Some("surfaces")
    );
    assert!(schema.metadata().contains_key("topo:settings"));
    let ids = batch
        .column_by_name("surface_id")
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap();
    assert_eq!(ids.value(0), "sdf-1");
    // Every column with a unit suffix carries that unit in its metadata.
    for f in schema.fields() {
        let unit = f
            .metadata()
            .get(tables::META_UNIT)
            .expect("every field has a unit entry");
        if f.name().ends_with("_1_um") {
            assert_eq!(unit, "1/um", "{}", f.name());
        } else if f.name().ends_with("_um") {
            assert_eq!(unit, "um", "{}", f.name());
        } else if f.name().ends_with("_pct") {
            assert_eq!(unit, "%", "{}", f.name());
        }
    }
    // dx of the SDF sample is 1 um in the file (peer_values.json).
    let pv = common::peer_values();
    let dx = batch
        .column_by_name("dx_um")
        .unwrap()
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap();
    let dx_ref = pv["sdf-1.sdf"]["dx_um"].as_f64().unwrap();
    assert!(common::rel(dx.value(0), dx_ref) < 1e-9, "{} vs {dx_ref}", dx.value(0));
    assert!(!dx.is_null(0));
}

#[test]
fn collect_inputs_skips_unsupported_files_in_directories_but_names_missing_paths() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.md"), "x").unwrap();
    std::fs::write(dir.path().join("a.sdf"), "x").unwrap();
    let files = collect_inputs(&[dir.path().to_path_buf()]).unwrap();
    assert_eq!(files, vec![dir.path().join("a.sdf")]);
    let missing = PathBuf::from("/nonexistent/scan.x3p");
    let e = collect_inputs(&[missing]).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/scan.x3p"), "{e}");
}

#[test]
fn settings_errors_name_the_key() {
    let bad_unit = "[form]\ntype='plane'\n[s_filter]\ntype='none'\n[l_filter]\ntype='gaussian'\ncutoff='800 bar'\n";
    let e = IngestSettings::from_toml_str(bad_unit).unwrap_err().to_string();
    assert!(e.contains("l_filter.cutoff"), "{e}");
    let missing = "[form]\ntype='plane'\n[s_filter]\ntype='none'\n";
    let e = IngestSettings::from_toml_str(missing).unwrap_err().to_string();
    assert!(e.contains("l_filter"), "{e}");
    let unknown = "[form]\ntype='plane'\n[s_filter]\ntype='none'\n[l_filter]\ntype='none'\n[colour]\nx=1\n";
    let e = IngestSettings::from_toml_str(unknown).unwrap_err().to_string();
    assert!(e.contains("colour"), "an unknown section is named: {e}");
    let misspelt = "[form]\ntype='polynomial'\nordr=2\n[s_filter]\ntype='none'\n[l_filter]\ntype='none'\n";
    let e = IngestSettings::from_toml_str(misspelt).unwrap_err().to_string();
    assert!(
        e.contains("ordr") || e.contains("order"),
        "a misspelt key is named: {e}"
    );
    // The shipped settings file parses.
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines/ingest.toml");
    let s = IngestSettings::from_toml_file(&shipped).unwrap();
    match s.l_filter {
        LFilter::RobustGaussian(c) => assert!((c - 800e-6).abs() < 1e-15, "{c}"),
        other => panic!("shipped L-filter is {other:?}"),
    }
}

#[test]
fn atomic_writer_leaves_no_partial_file_on_failure() {
    let dir = tempfile::tempdir().unwrap();
    // Target is a directory: the rename must fail and the temp file must be cleaned up.
    let target = dir.path().join("table.parquet");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("x"), "keep").unwrap();
    assert!(tables::write_bytes_atomic(&target, b"data").is_err());
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["table.parquet".to_string()]);
}

#[test]
fn characterise_writes_both_tables_and_reports_a_flat_surface() {
    use topo::pipeline::characterise::{characterise_all, select_surfaces, CharacteriseSettings};
    let dir = tempfile::tempdir().unwrap();
    // A rough surface (shared synthetic Gaussian, 1 um spacing from its sidecar) and a perfectly flat one.
    let gauss = dir.path().join("gauss.npy");
    std::fs::copy(common::sample("synthetic/gauss_iso_256.npy"), &gauss).unwrap();
    std::fs::write(dir.path().join("gauss.json"), r#"{"dx_um": 1.0, "z_unit": "um"}"#).unwrap();
    let flat = dir.path().join("flat.csv");
    std::fs::write(&flat, "1,1,1,1,1,1\n".repeat(6)).unwrap();
    std::fs::write(dir.path().join("flat.json"), r#"{"dx_um": 1.0, "z_unit": "um"}"#).unwrap();
    let out = dir.path().join("out");
    let report = ingest_batch(&[gauss, flat], &settings_plane(), &out, &|_| {}).unwrap();
    assert_eq!(report.surfaces.len(), 2, "{:?}", report.failures);
    let toml = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines/characterise.toml"))
        .unwrap()
        .replace("max_points = 256", "max_points = 64")
        .replace("sliding_axis = \"y\"", "sliding_axis = \"x\"");
    let settings = CharacteriseSettings::from_toml_str(&toml).unwrap();
    let inputs = select_surfaces(&out, &[]).unwrap();
    let r = characterise_all(&out, &inputs, false, &settings, &|_| {}).unwrap();
    assert_eq!(r.done, vec!["gauss".to_string()]);
    assert_eq!(r.failures.len(), 1);
    assert!(r.failures[0].1.contains("flat"), "{:?}", r.failures);
    let ff = tables::read_parquet(&out.join("flow_factors.parquet")).unwrap();
    let n_levels = settings.flow.h_over_sigma.len();
    assert_eq!(ff.num_rows(), 2 * n_levels, "numerical + fit rows");
    let phi_x = tables::column_f64(&ff, "phi_x", &out).unwrap();
    // Flow factors approach 1 at large separation (Patir & Cheng's limit), for the scan and the fit alike.
    assert!(
        (phi_x[n_levels - 1] - 1.0).abs() < 0.1 && (phi_x[2 * n_levels - 1] - 1.0).abs() < 0.1,
        "{phi_x:?}"
    );
    let cc = tables::read_parquet(&out.join("contact_curves.parquet")).unwrap();
    assert_eq!(cc.num_rows(), 3 * settings.contact_h_over_sigma.len());
    let p = tables::column_f64(&cc, "contact_pressure_Pa", &out).unwrap();
    let unit = cc.schema().field_with_name("contact_pressure_Pa").unwrap().metadata()[tables::META_UNIT].clone();
    assert_eq!(unit, "Pa");
    // Every model's pressure falls as the separation grows.
    for m in p.chunks(settings.contact_h_over_sigma.len()) {
        assert!(m.windows(2).all(|w| w[1] <= w[0]), "{m:?}");
    }
    assert!(out.join("plots").join("gauss_contact.svg").exists());
    assert!(
        out.join("plots").join("gauss_contact.png").exists()
            && out.join("plots").join("gauss_flow_factors.png").exists()
    );
    // A missing key names it.
    let e = CharacteriseSettings::from_toml_str(&toml.replace("hardness = \"2.45 GPa\"", ""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("hardness"), "{e}");
}

/// An X3P with an annotation mask (x3ptools layout, built in `formats.rs`): every measured point by
/// default, the background's measured points with `[mask] annotated_regions = "exclude"` or
/// `topo ingest --exclude-annotated`; checked against statistics of the typed heights.
#[test]
fn ingest_evaluates_all_measured_points_or_excludes_annotated_regions() {
    use crate::formats::{build, height, region, HOLES, NX, NY, X3PTOOLS};
    use topo::formats::AnnotatedRegions;
    use topo::pipeline::ingest::ingest_file;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("land.x3p");
    std::fs::write(&file, build(&X3PTOOLS)).unwrap();
    // test-local mean, Sq, Sp, Sv (m) of the measured points that `keep`
    let expect = |keep: &dyn Fn(usize, usize) -> bool| {
        let v: Vec<f64> = (0..NY)
            .flat_map(|i| (0..NX).map(move |j| (i, j)))
            .filter(|&(i, j)| !HOLES.contains(&(i, j)) && keep(i, j))
            .map(|(i, j)| height(i, j))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sq = (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        (sq, max - mean, mean - min, v.len())
    };
    let toml = |choice: &str| {
        format!("[form]\ntype='none'\n[s_filter]\ntype='none'\n[l_filter]\ntype='none'\n[mask]\nannotated_regions = '{choice}'\n")
    };
    let include = IngestSettings::from_toml_str(&toml("include")).unwrap();
    let exclude = IngestSettings::from_toml_str(&toml("exclude")).unwrap();
    assert_eq!(
        (include.read.annotated, exclude.read.annotated),
        (AnnotatedRegions::Include, AnnotatedRegions::Exclude)
    );
    assert!(exclude.describe().contains("annotated mask regions: excluded") && !include.describe().contains("mask"));
    let e = IngestSettings::from_toml_str(&toml("sometimes"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("mask.annotated_regions") && e.contains("sometimes"), "{e}");
    let shipped =
        IngestSettings::from_toml_file(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines/ingest.toml"))
            .unwrap();
    assert_eq!(
        shipped.read.annotated,
        AnnotatedRegions::Include,
        "the default evaluates every measured point"
    );

    for (settings, keep) in [
        (&include, &(|_, _| true) as &dyn Fn(usize, usize) -> bool),
        (&exclude, &|i, j| region(i, j) == 0),
    ] {
        let (row, map) = ingest_file(&file, settings).unwrap();
        let (sq, sp, sv, n) = expect(keep);
        let r = &row.roughness;
        assert_eq!(map.n_valid(), n);
        for (what, ours, want) in [("Sq", r.sq, sq), ("Sp", r.sp, sp), ("Sv", r.sv, sv)] {
            assert!(
                common::rel(ours, want) < 1e-12,
                "{}: {what} {ours} vs {want}",
                settings.describe()
            );
        }
        // the file's non-measured points only: excluded points were measured
        assert!(
            common::rel(row.mask_fraction, HOLES.len() as f64 / (NX * NY) as f64) < 1e-15,
            "{}",
            row.mask_fraction
        );
    }

    // the CLI flag
    let out = dir.path().join("out");
    let cfg = dir.path().join("ingest.toml");
    std::fs::write(&cfg, toml("include")).unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_topo"))
        .args(["ingest", "--quiet", "--exclude-annotated", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let batch = tables::read_parquet(&out.join("surfaces.parquet")).unwrap();
    let settings = batch.schema().metadata()["topo:settings"].clone();
    assert!(settings.contains("annotated mask regions: excluded"), "{settings}");
    let sq = tables::column_f64(&batch, "Sq_um", &out).unwrap();
    let (want, ..) = expect(&|i, j| region(i, j) == 0);
    assert!(common::rel(sq[0] * 1e-6, want) < 1e-12, "{} um vs {want} m", sq[0]);
}
