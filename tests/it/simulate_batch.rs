//! `topo simulate` batches (issue 6): a case runs once, a re-run skips it, `force` redoes it, shards split
//! the case list exactly, failures are listed and leave no stale rows, and the summary reads back in Python
//! the way an analyst reads it.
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

    // The analyst's view: pyarrow reads the summary and a unit from the field metadata.
    let python = PathBuf::from("/work/venv-peers/bin/python");
    if !python.exists() {
        println!("skipped the Python read-back: {} not found", python.display());
        return;
    }
    let script = format!(
        "import pyarrow.parquet as pq\nt = pq.read_table({:?})\nassert t.num_rows == 1\nf = t.schema.field('fmep_bar_total')\nprint(f.metadata[b'topo:unit'].decode(), t.column('surface_id')[0].as_py(), t.column('load_point')[0].as_py())\nimport pyarrow.dataset as ds\nd = ds.dataset({:?}, format='parquet', partitioning='hive')\nprint(d.to_table().num_rows)\n",
        out.join("summary.parquet").display().to_string(),
        out.join("traces").display().to_string()
    );
    let o = std::process::Command::new(&python)
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "bar gauss 3", "{text}");
    // one row per crank step of the last cycle: 720 deg / 1 deg
    assert_eq!(lines[1], "720", "{text}");
}
