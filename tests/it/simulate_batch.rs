//! `topo simulate` batches (issue 6): a case runs once, a re-run skips it, `force` redoes it, shards split
//! the case list exactly, failures are listed and leave no stale rows, and the summary reads back in Python
//! the way an analyst reads it (pyarrow, with a committed fixture of what it read).
use std::path::PathBuf;
use topo::pipeline::simulate::batch::{
    assemble_summary, case_summary_path, run_cases, trace_plot_path, traces_path, BatchInputs, Case, Shard,
};
use topo::pipeline::simulate::config::ModelConfig;

fn quick_config() -> ModelConfig {
    let mut cfg = ModelConfig::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines")).unwrap();
    cfg.settings.crank_step = 1f64.to_radians();
    cfg.settings.cells_per_ring = 30;
    cfg.settings.max_cycles = 1;
    cfg
}

#[test]
fn shards_partition_the_cases_deterministically() {
    let cases: Vec<Case> = (0..23)
        .map(|i| Case {
            surface: format!("s{}", i / 8),
            load_point: 1 + i % 8,
        })
        .collect();
    let mut all: Vec<Case> = Vec::new();
    for k in 1..=4 {
        let s = Shard::parse(&format!("{k}/4")).unwrap();
        let part = s.select(&cases);
        assert_eq!(part, s.select(&cases), "deterministic");
        assert!(part.len() == 5 || part.len() == 6, "balanced: {}", part.len());
        all.extend(part);
    }
    all.sort_by(|a, b| (a.surface.clone(), a.load_point).cmp(&(b.surface.clone(), b.load_point)));
    assert_eq!(all, cases, "every case in exactly one shard");
    for bad in ["0/4", "5/4", "x/4", "3"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn cases_skip_when_up_to_date_and_failures_are_listed() {
    let dir = tempfile::tempdir().unwrap();
    let out = crate::readers::pipeline_out(dir.path());
    let cfg = quick_config();
    let inputs = BatchInputs {
        out: out.clone(),
        scans: vec![],
        characterise_settings: None,
        force: false,
    };
    let ok = Case {
        surface: "gauss".into(),
        load_point: 3,
    };
    let missing = Case {
        surface: "no_such_surface".into(),
        load_point: 3,
    };
    let cases = vec![ok.clone(), missing.clone()];
    let r1 = run_cases(&cfg, &cases, &inputs, &|_, _| {}).unwrap();
    assert_eq!(r1.done, vec![ok.clone()], "{:?}", r1.failures);
    assert_eq!(r1.failures.len(), 1);
    assert!(r1.failures[0].1.contains("no_such_surface"), "{}", r1.failures[0].1);
    assert!(traces_path(&out, &ok).exists() && case_summary_path(&out, &ok).exists());
    for what in ["film", "friction", "land_pressure"] {
        let svg = std::fs::read_to_string(trace_plot_path(&out, &ok, what)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("load point 3"), "{what}");
        let png = std::fs::read(trace_plot_path(&out, &ok, what).with_extension("png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{what}: PNG next to the SVG");
    }
    assert!(r1.plot_warnings.is_empty(), "{:?}", r1.plot_warnings);
    // unchanged inputs: skipped; force: redone
    let r2 = run_cases(&cfg, &[ok.clone()], &inputs, &|_, _| {}).unwrap();
    assert_eq!((r2.done.len(), r2.skipped.len()), (0, 1));
    let forced = BatchInputs {
        force: true,
        ..inputs.clone()
    };
    let r3 = run_cases(&cfg, &[ok.clone()], &forced, &|_, _| {}).unwrap();
    assert_eq!((r3.done.len(), r3.skipped.len()), (1, 0));
    // A PNG that cannot be written (a directory in its place) is a warning naming the file; the case
    // completes and the other figures are written.
    let film_png = trace_plot_path(&out, &ok, "film").with_extension("png");
    std::fs::remove_file(&film_png).unwrap();
    std::fs::create_dir(&film_png).unwrap();
    let r4 = run_cases(&cfg, &[ok.clone()], &forced, &|_, _| {}).unwrap();
    assert_eq!((r4.done.len(), r4.failures.len()), (1, 0));
    assert_eq!(r4.plot_warnings.len(), 1, "{:?}", r4.plot_warnings);
    assert!(r4.plot_warnings[0].contains("lp3_film.png"), "{}", r4.plot_warnings[0]);
    assert!(trace_plot_path(&out, &ok, "friction").with_extension("png").exists());
    std::fs::remove_dir(&film_png).unwrap();
    // a changed model file (here: its hash) re-runs the case
    let mut changed = cfg.clone();
    changed.hash.push('x');
    let r4 = run_cases(&changed, &[ok.clone()], &inputs, &|_, _| {}).unwrap();
    assert_eq!(r4.done.len(), 1);
    assert_eq!(assemble_summary(std::slice::from_ref(&out), &out).unwrap(), 1);

    // The analyst's view: what pyarrow read from a batch like this one (tests/fixtures/README.md), read
    // here with arrow-rs from the files just written.
    let fixture = summary_readback_fixture();
    let got = batch_facts(&out);
    assert_matches_peer(&got, &fixture, "summary.parquet and traces vs pyarrow's read of them");
}

/// What pyarrow read from the summary and traces of this batch (tests/fixtures/summary_readback_pyarrow.json).
fn summary_readback_fixture() -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/summary_readback_pyarrow.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Arrow type as pyarrow prints it (`str(field.type)`).
fn pyarrow_type(t: &arrow_schema::DataType) -> String {
    use arrow_schema::DataType as D;
    match t {
        D::Float64 => "double".into(),
        D::Float32 => "float".into(),
        D::Int64 => "int64".into(),
        D::Int32 => "int32".into(),
        D::UInt32 => "uint32".into(),
        D::UInt64 => "uint64".into(),
        D::Utf8 => "string".into(),
        D::LargeUtf8 => "large_string".into(),
        D::Boolean => "bool".into(),
        other => format!("{other:?}"),
    }
}

/// The facts `summary_readback.py` prints, read with arrow-rs from `out/summary.parquet` and the trace files
/// under `out/traces/surface=<id>/` (the hive partition key from the folder name, as pyarrow takes it).
fn batch_facts(out: &std::path::Path) -> serde_json::Value {
    use serde_json::{json, Map, Value};
    let path = out.join("summary.parquet");
    let t = topo::tables::read_parquet(&path).unwrap();
    let types: Map<String, Value> = t
        .schema()
        .fields()
        .iter()
        .map(|f| (f.name().clone(), pyarrow_type(f.data_type()).into()))
        .collect();
    let units: Map<String, Value> = t
        .schema()
        .fields()
        .iter()
        .filter_map(|f| {
            f.metadata()
                .get("topo:unit")
                .map(|u| (f.name().clone(), u.clone().into()))
        })
        .collect();
    let lp = t
        .column_by_name("load_point")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow_array::Int64Array>()
        .unwrap()
        .value(0);
    let (mut trace_rows, mut partitions, mut trace_types) = (0, Vec::new(), Map::new());
    for part in std::fs::read_dir(out.join("traces")).unwrap() {
        let part = part.unwrap().path();
        let name = part.file_name().unwrap().to_string_lossy().to_string();
        let value = name
            .strip_prefix("surface=")
            .unwrap_or_else(|| panic!("{name}: not a hive partition"));
        partitions.push(Value::from(value));
        for f in std::fs::read_dir(&part).unwrap() {
            let b = topo::tables::read_parquet(&f.unwrap().path()).unwrap();
            trace_rows += b.num_rows();
            for fl in b.schema().fields() {
                trace_types.insert(fl.name().clone(), pyarrow_type(fl.data_type()).into());
            }
        }
    }
    // pyarrow adds the partition key as a column of the dataset
    trace_types.insert("surface".into(), "string".into());
    partitions.sort_by(|a, b| a.as_str().cmp(&b.as_str()));
    json!({
        "summary_rows": t.num_rows(),
        "summary_types": types,
        "summary_units": units,
        "surface_id": topo::tables::column_str(&t, "surface_id", &path).unwrap()[0],
        "load_point": lp,
        "trace_rows": trace_rows,
        "trace_types": trace_types,
        "trace_partition_values": partitions,
    })
}

/// The fresh files against what the peer read: every column the peer read is there with its type and unit
/// (columns added since are allowed: the peer read every type they use), the same keys and row counts.
fn assert_matches_peer(got: &serde_json::Value, peer: &serde_json::Value, what: &str) {
    for k in [
        "summary_rows",
        "surface_id",
        "load_point",
        "trace_rows",
        "trace_partition_values",
    ] {
        assert_eq!(got[k], peer[k], "{what}: {k}");
    }
    for k in ["summary_types", "summary_units", "trace_types"] {
        let (g, p) = (got[k].as_object().unwrap(), peer[k].as_object().unwrap());
        for (name, v) in p {
            assert_eq!(g.get(name), Some(v), "{what}: {k}: column {name}");
        }
        if k.ends_with("types") {
            let known: Vec<&serde_json::Value> = p.values().collect();
            for (name, v) in g {
                assert!(
                    known.contains(&v),
                    "{what}: {k}: column {name} of type {v}, a type the peer never read"
                );
            }
        }
    }
}

#[test]
#[ignore = "needs a Python with pyarrow: TOPO_PEER_PYTHON=/path/to/python cargo test --release --test it simulate_batch::summary_and_traces_read_back -- --ignored"]
fn summary_and_traces_read_back_in_pyarrow() {
    let python = crate::analyse::peer_python();
    let dir = tempfile::tempdir().unwrap();
    let out = crate::readers::pipeline_out(dir.path());
    let cfg = quick_config();
    let inputs = BatchInputs {
        out: out.clone(),
        scans: vec![],
        characterise_settings: None,
        force: false,
    };
    let case = Case {
        surface: "gauss".into(),
        load_point: 3,
    };
    let r = run_cases(&cfg, std::slice::from_ref(&case), &inputs, &|_, _| {}).unwrap();
    assert_eq!(r.done, vec![case], "{:?}", r.failures);
    assert_eq!(assemble_summary(std::slice::from_ref(&out), &out).unwrap(), 1);
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/summary_readback.py");
    let o = std::process::Command::new(&python)
        .arg(script)
        .arg(out.join("summary.parquet"))
        .arg(out.join("traces"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    println!("{stdout}");
    let peer: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // one row per crank step of the last cycle: 720 deg / 1 deg
    assert_eq!(peer["trace_rows"], 720, "{stdout}");
    assert_eq!(peer["summary_units"]["fmep_bar_total"], "bar");
    // What pyarrow reads today is what arrow-rs reads, and the committed fixture is what it read then (else
    // the fixture is stale: the peer's JSON above replaces it, after review).
    assert_matches_peer(&batch_facts(&out), &peer, "arrow-rs vs pyarrow today");
    assert_matches_peer(&peer, &summary_readback_fixture(), "pyarrow today vs the fixture");
}
