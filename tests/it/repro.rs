//! Bit-reproducible results, independent of the thread count (ARCHITECTURE.md, issue 14 §3).
//!
//! * The library: the roughness row, form removal and the L-filters of a seeded liner computed in a local
//!   rayon pool of 1 and of 4 threads have the same bits.
//! * The binary: ingest + characterise + one simulate case run with `RAYON_NUM_THREADS=1`, `=2` and `=4` on
//!   the same scan, in separate output folders, write the same Parquet files with the same values bit for bit
//!   (floats compared through `to_bits`), the same schemas and metadata, and the same height maps.
//!
//! No result table may hold a run-dependent value (wall time, timestamp, host): [`RUN_DEPENDENT`] lists the
//! columns that would be exempt, with the reason, and is empty.
use arrow_array::{Array, ArrayRef, Float32Array, Float64Array, RecordBatch, RecordBatchReader};
use arrow_schema::DataType;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use topo::characterise::Roughness;
use topo::surface::filter::{gaussian_highpass, robust_gaussian_lowpass};
use topo::surface::level::remove_polynomial;
use topo::surface::HeightMap;

/// Columns of the result tables whose values legitimately change from run to run, as (table file name,
/// column, why). None: timings are printed, never stored.
const RUN_DEPENDENT: &[(&str, &str, &str)] = &[];

/// `f` in a local rayon pool of `threads` threads.
fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
        .install(f)
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bundled generator's configuration with a `n` × `n` grid (same spacing), for one small liner.
fn small_synth_config(n: usize) -> String {
    let text = std::fs::read_to_string(repo().join("pipelines/synth.toml")).expect("pipelines/synth.toml");
    let mut out = String::new();
    let mut in_grid = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            in_grid = t.starts_with("[grid]");
        }
        if in_grid && (t.starts_with("nx") || t.starts_with("ny")) {
            out.push_str(&format!("{} = {n}\n", &t[..2]));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// An `n` × `n` plateau-honed liner (bundled liner_03 on a smaller grid) from the seeded generator.
fn liner(n: usize) -> HeightMap {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = dir.path().join("synth.toml");
    std::fs::write(&cfg_path, small_synth_config(n)).unwrap();
    let cfg = topo::synth::SynthConfig::from_toml_file(&cfg_path).unwrap();
    let spec = cfg
        .surfaces
        .iter()
        .find(|s| s.name == "liner_03")
        .expect("liner_03 in synth.toml");
    topo::synth::generate(&cfg.grid, &spec.params, spec.seed).unwrap()
}

fn bits(map: &HeightMap) -> Vec<u64> {
    map.heights().iter().map(|v| v.to_bits()).collect()
}

/// The ingest chain in the library (quadric form, robust and plain Gaussian L-filters, every roughness
/// parameter) with 1 and with 4 threads: the same bits, value by value.
#[test]
fn ingest_kernels_have_the_same_bits_at_1_and_4_threads() {
    let raw = liner(400);
    let chain = || {
        let levelled = remove_polynomial(&raw, 2).unwrap();
        let robust = robust_gaussian_lowpass(&levelled, 80e-6).unwrap();
        let rough = gaussian_highpass(&levelled, 80e-6).unwrap();
        let params = Roughness::compute(&rough).unwrap();
        (levelled, robust, rough, params)
    };
    let one = on_threads(1, chain);
    let four = on_threads(4, chain);
    for (what, a, b) in [
        ("quadric form removal", &one.0, &four.0),
        ("robust Gaussian reference", &one.1, &four.1),
        ("Gaussian high-pass", &one.2, &four.2),
    ] {
        let differ = bits(a).iter().zip(bits(b)).filter(|(x, y)| **x != *y).count();
        assert_eq!(differ, 0, "{what}: {differ} of {} heights differ", a.heights().len());
    }
    let (p1, p4) = (one.3.columns(), four.3.columns());
    assert_eq!(p1.len(), p4.len());
    let differ: Vec<String> = p1
        .iter()
        .zip(&p4)
        .filter(|(a, b)| a.value.to_bits() != b.value.to_bits())
        .map(|(a, b)| format!("{}: {:e} vs {:e}", a.name, a.value, b.value))
        .collect();
    assert!(
        differ.is_empty(),
        "roughness parameters differ between 1 and 4 threads: {differ:?}"
    );
}

/// Every `*.parquet` and `*.npy` under `root`, by path relative to it.
fn outputs(root: &Path) -> BTreeMap<PathBuf, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().path()) {
            if e.is_dir() {
                stack.push(e);
            } else if e.extension().is_some_and(|x| x == "parquet" || x == "npy") {
                out.insert(e.strip_prefix(root).unwrap().to_path_buf(), e);
            }
        }
    }
    out
}

fn read_table(path: &Path) -> RecordBatch {
    let file = std::fs::File::open(path).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .build()
        .unwrap();
    let schema = reader.schema();
    let batches: Vec<RecordBatch> = reader.map(|b| b.unwrap()).collect();
    arrow_select::concat::concat_batches(&schema, &batches).unwrap()
}

/// The first difference between two arrays of one column (None: the same values bit for bit), and the
/// number of float values compared.
fn first_difference(a: &dyn Array, b: &dyn Array, floats: &mut usize) -> Option<String> {
    if a.data_type() != b.data_type() || a.len() != b.len() {
        return Some(format!(
            "{:?}[{}] vs {:?}[{}]",
            a.data_type(),
            a.len(),
            b.data_type(),
            b.len()
        ));
    }
    if a.nulls() != b.nulls() {
        return Some("null masks differ".into());
    }
    macro_rules! floats {
        ($t:ty) => {{
            let (x, y) = (
                a.as_any().downcast_ref::<$t>().unwrap(),
                b.as_any().downcast_ref::<$t>().unwrap(),
            );
            *floats += x.len();
            (0..x.len())
                .find(|&i| x.value(i).to_bits() != y.value(i).to_bits())
                .map(|i| format!("row {i}: {:e} vs {:e}", x.value(i), y.value(i)))
        }};
    }
    match a.data_type() {
        DataType::Float64 => floats!(Float64Array),
        DataType::Float32 => floats!(Float32Array),
        DataType::List(_) => {
            let (x, y) = (
                a.as_any().downcast_ref::<arrow_array::ListArray>().unwrap(),
                b.as_any().downcast_ref::<arrow_array::ListArray>().unwrap(),
            );
            if x.value_offsets() != y.value_offsets() {
                return Some("list offsets differ".into());
            }
            first_difference(x.values().as_ref(), y.values().as_ref(), floats).map(|d| format!("list values: {d}"))
        }
        DataType::LargeList(_) => {
            let (x, y) = (
                a.as_any().downcast_ref::<arrow_array::LargeListArray>().unwrap(),
                b.as_any().downcast_ref::<arrow_array::LargeListArray>().unwrap(),
            );
            if x.value_offsets() != y.value_offsets() {
                return Some("list offsets differ".into());
            }
            first_difference(x.values().as_ref(), y.values().as_ref(), floats).map(|d| format!("list values: {d}"))
        }
        DataType::FixedSizeList(..) => {
            let (x, y) = (
                a.as_any().downcast_ref::<arrow_array::FixedSizeListArray>().unwrap(),
                b.as_any().downcast_ref::<arrow_array::FixedSizeListArray>().unwrap(),
            );
            first_difference(x.values().as_ref(), y.values().as_ref(), floats).map(|d| format!("list values: {d}"))
        }
        DataType::Struct(_) => {
            let (x, y) = (
                a.as_any().downcast_ref::<arrow_array::StructArray>().unwrap(),
                b.as_any().downcast_ref::<arrow_array::StructArray>().unwrap(),
            );
            x.columns()
                .iter()
                .zip(y.columns())
                .enumerate()
                .find_map(|(k, (p, q)): (usize, (&ArrayRef, &ArrayRef))| {
                    first_difference(p.as_ref(), q.as_ref(), floats).map(|d| format!("field {k}: {d}"))
                })
        }
        // integers, strings, booleans: exact by nature
        _ => (a.to_data() != b.to_data()).then(|| "values differ".to_string()),
    }
}

/// `topo` with `RAYON_NUM_THREADS = threads`, in `cwd`; panics with its output unless it succeeds.
fn topo(threads: usize, cwd: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_topo"))
        .current_dir(cwd)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "topo {} (RAYON_NUM_THREADS={threads}): {:?}\nstdout: {}\nstderr: {}",
        args.join(" "),
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The cheapest settings the files allow: characterisation with few levels and a 64-point contact
/// window, the pack at the coarsest crank step (2.5°, the limit is 0.05 rad) and 20 cells per ring, one
/// settling and one reported cycle.
fn write_cheap_settings(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let ingest = dir.join("ingest.toml");
    std::fs::write(
        &ingest,
        "[form]\ntype = \"polynomial\"\norder = 2\n[s_filter]\ntype = \"none\"\n\
         [l_filter]\ntype = \"gaussian\"\ncutoff = \"80 um\"\n",
    )
    .unwrap();
    let characterise = dir.join("characterise.toml");
    let text = std::fs::read_to_string(repo().join("pipelines/characterise.toml")).unwrap();
    let text = text
        .replace(
            "h_over_sigma = { from = 0.5, to = 6.0, levels = 15 }",
            "h_over_sigma = { from = 0.5, to = 6.0, levels = 4 }",
        )
        .replace(
            "h_over_sigma = { from = 0.25, to = 4.0, levels = 16 }",
            "h_over_sigma = { from = 0.25, to = 4.0, levels = 6 }",
        )
        .replace("max_points = 256", "max_points = 64");
    assert!(text.contains("levels = 4 }") && text.contains("levels = 6 }") && text.contains("max_points = 64"));
    std::fs::write(&characterise, text).unwrap();
    let model = dir.join("model");
    std::fs::create_dir(&model).unwrap();
    for f in ["engine.toml", "ringpack.toml", "lubricant.toml", "loadmap.toml"] {
        std::fs::copy(repo().join("pipelines").join(f), model.join(f)).unwrap();
    }
    let mut sim = String::new();
    for line in std::fs::read_to_string(repo().join("pipelines/simulate.toml"))
        .unwrap()
        .lines()
    {
        let key = line.split('=').next().unwrap_or("").trim();
        let value = match key {
            "crank_step" | "settle_crank_step" => Some("\"2.5 deg\""),
            "cells_per_ring" | "settle_cells_per_ring" => Some("20"),
            "liner_cells" => Some("400"),
            "settle_cycles" | "max_cycles" => Some("1"),
            _ => None,
        };
        match value {
            Some(v) => sim.push_str(&format!("{key} = {v}\n")),
            None => {
                sim.push_str(line);
                sim.push('\n');
            }
        }
    }
    std::fs::write(model.join("simulate.toml"), sim).unwrap();
    (ingest, characterise, model)
}

/// The differences between the outputs under `a_root` (1 thread) and `b_root` (`threads` threads): every
/// `*.parquet` value bit for bit, schemas and metadata, `*.npy` bytes; and the number of floats compared.
fn output_differences(a_root: &Path, b_root: &Path, threads: usize) -> (usize, Vec<String>) {
    let (a, b) = (outputs(a_root), outputs(b_root));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "the same files with 1 and {threads} threads"
    );
    for want in [
        "surfaces.parquet",
        "flow_factors.parquet",
        "contact_curves.parquet",
        "summary.parquet",
        "heights/liner_03.npy",
        "cases/liner_03/lp5_2d.parquet",
        "traces/surface=liner_03/lp5_2d.parquet",
    ] {
        assert!(a.contains_key(Path::new(want)), "{want} written: {:?}", a.keys());
    }
    let (mut floats, mut differences) = (0usize, Vec::new());
    for (rel, pa) in &a {
        let pb = &b[rel];
        if rel.extension().is_some_and(|x| x == "npy") {
            if std::fs::read(pa).unwrap() != std::fs::read(pb).unwrap() {
                differences.push(format!("{}: bytes differ", rel.display()));
            }
            continue;
        }
        let (ta, tb) = (read_table(pa), read_table(pb));
        let file = rel.file_name().unwrap().to_str().unwrap();
        if ta.schema().metadata() != tb.schema().metadata() {
            differences.push(format!("{}: schema metadata differs", rel.display()));
        }
        for (k, field) in ta.schema().fields().iter().enumerate() {
            let name = field.name();
            let lower = name.to_lowercase();
            assert!(
                !["wall", "elapsed", "timestamp", "cpu_s", "hostname"]
                    .iter()
                    .any(|w| lower.contains(w)),
                "{}: column {name} looks run-dependent; results must not store it",
                rel.display()
            );
            if RUN_DEPENDENT.iter().any(|(f, c, _)| *f == file && c == name) {
                continue;
            }
            let Some(other) = tb.schema().fields().get(k).cloned() else {
                differences.push(format!(
                    "{}: column {name} missing in the {threads}-thread table",
                    rel.display()
                ));
                continue;
            };
            if field.as_ref() != other.as_ref() {
                differences.push(format!("{}: field {name}: {field:?} vs {other:?}", rel.display()));
                continue;
            }
            if let Some(d) = first_difference(ta.column(k).as_ref(), tb.column(k).as_ref(), &mut floats) {
                differences.push(format!("{}: {name}: {d}", rel.display()));
            }
        }
        if ta.num_columns() != tb.num_columns() {
            differences.push(format!("{}: column counts differ", rel.display()));
        }
    }
    (floats, differences)
}

/// ingest + characterise + simulate (one surface, one load point) with 1, 2 and 4 rayon threads write the
/// same tables, bit for bit.
#[test]
fn pipeline_outputs_have_the_same_bits_at_1_2_and_4_threads() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (ingest, characterise, model) = write_cheap_settings(root);
    // The scan: a 384 × 384 bundled liner (several work items of every parallel kernel), written by topo
    // synth once; every run reads the same file.
    let synth_cfg = root.join("synth.toml");
    std::fs::write(&synth_cfg, small_synth_config(384)).unwrap();
    let scans = root.join("scans");
    topo(
        2,
        root,
        &[
            "synth",
            "--config",
            synth_cfg.to_str().unwrap(),
            "--out",
            scans.to_str().unwrap(),
            "--only",
            "liner_03",
        ],
    );
    let scan = scans.join("liner_03.x3p");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    for threads in [1usize, 2, 4] {
        let run = root.join(format!("threads{threads}"));
        std::fs::create_dir(&run).unwrap();
        let out = s(&run.join("out"));
        topo(
            threads,
            &run,
            &["ingest", &s(&scan), "--config", &s(&ingest), "--out", &out, "--quiet"],
        );
        topo(
            threads,
            &run,
            &["characterise", "--config", &s(&characterise), "--out", &out, "--quiet"],
        );
        topo(
            threads,
            &run,
            &[
                "simulate",
                "--surface",
                "liner_03",
                "--load-point",
                "5",
                "--config",
                &s(&model),
                "--out",
                &out,
                "--quiet",
            ],
        );
    }
    let (mut floats, mut differences) = (0, Vec::new());
    for threads in [2, 4] {
        let (f, d) = output_differences(
            &root.join("threads1/out"),
            &root.join(format!("threads{threads}/out")),
            threads,
        );
        floats += f;
        differences.extend(d.into_iter().map(|d| format!("{threads} threads: {d}")));
    }
    assert!(floats > 1000, "only {floats} float values compared");
    assert!(
        differences.is_empty(),
        "{} differences from the 1-thread run ({floats} floats compared):\n{}",
        differences.len(),
        differences.join("\n")
    );
}
