//! The model configuration of `pipelines/`: the shipped files load, and bad files give errors naming the
//! file, the key and the expected unit.
use std::path::{Path, PathBuf};
use topo::pipeline::simulate::config::{Combustion, Face, ModelConfig, MODEL_FILES};

fn pipelines() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("pipelines")
}

/// Copy the shipped model files into a temp dir, replacing `needle` by `replacement` in `file`.
fn edited(file: &str, needle: &str, replacement: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for f in MODEL_FILES {
        let mut text = std::fs::read_to_string(pipelines().join(f)).unwrap();
        if f == file {
            assert!(text.contains(needle), "{needle:?} not in {f}");
            text = text.replacen(needle, replacement, 1);
        }
        std::fs::write(dir.path().join(f), text).unwrap();
    }
    let p = dir.path().to_path_buf();
    (dir, p)
}

fn error_of(dir: &Path) -> String {
    ModelConfig::load(dir).unwrap_err().to_string()
}

#[test]
fn shipped_model_matches_physics_md_engine() {
    let m = ModelConfig::load(&pipelines()).unwrap();
    // physics.md §1: bore 130, stroke 160, conrod 255 mm, CR 17.5; table 4.1: eight load points.
    assert_eq!((m.engine.bore, m.engine.stroke, m.engine.conrod), (0.13, 0.16, 0.255));
    assert_eq!(m.engine.compression_ratio, 17.5);
    assert!(matches!(m.engine.combustion, Combustion::Wiebe(w) if (w.p_bdc - 3.2e5).abs() < 1e-6));
    assert_eq!(m.rings.len(), 3);
    assert!((m.rings[0].height - 3.9e-3).abs() < 1e-12 && (m.rings[1].height - 2.95e-3).abs() < 1e-12);
    assert!(matches!(m.rings[2].face, Face::TwoLand { .. }));
    assert_eq!(m.load_map.len(), 8);
    let rpm: Vec<(i64, i64)> = m
        .load_map
        .iter()
        .map(|p| (p.rpm().round() as i64, (p.load * 100.0).round() as i64))
        .collect();
    assert_eq!(
        rpm,
        [
            (1200, 25),
            (1200, 50),
            (1200, 100),
            (1200, 110),
            (1600, 110),
            (1800, 25),
            (1800, 100),
            (1800, 110)
        ]
    );
    // 15W-40 Vogel law of physics.md at 100 degC: 0.012121 Pa s.
    assert!((m.lubricant.lubricant.mu_vogel(373.15) - 0.012121).abs() < 2e-6);
    assert_eq!(m.hash.len(), 64);
}

#[test]
fn hash_changes_with_any_file() {
    let base = ModelConfig::load(&pipelines()).unwrap().hash;
    let (_d, dir) = edited("simulate.toml", "max_cycles = 3", "max_cycles = 2");
    assert_ne!(ModelConfig::load(&dir).unwrap().hash, base);
}

#[test]
fn missing_key_names_file_key_and_unit() {
    let (_d, dir) = edited("engine.toml", "bore = \"130 mm\"\n", "");
    let e = error_of(&dir);
    assert!(
        e.contains("engine.toml") && e.contains("engine.bore") && e.contains("Length"),
        "{e}"
    );
}

#[test]
fn wrong_unit_names_the_key() {
    let (_d, dir) = edited(
        "ringpack.toml",
        "tangential_tension = \"30 N\"",
        "tangential_tension = \"30 mm\"",
    );
    let e = error_of(&dir);
    assert!(
        e.contains("ringpack.toml") && e.contains("ring[0].tangential_tension") && e.contains("30 N"),
        "{e}"
    );
}

#[test]
fn impossible_value_and_unknown_key_are_errors() {
    let (_d, dir) = edited("engine.toml", "bore = \"130 mm\"", "bore = \"-130 mm\"");
    assert!(error_of(&dir).contains("engine.bore"));
    let (_d, dir) = edited("simulate.toml", "ring_lift = true", "ring_lfit = true");
    let e = error_of(&dir);
    assert!(e.contains("effects.ring_lfit") && e.contains("unknown key"), "{e}");
    let (_d, dir) = edited("ringpack.toml", "position = \"27.9 mm\"", "position = \"19 mm\"");
    assert!(error_of(&dir).contains("overlaps"));
    let (_d, dir) = edited(
        "engine.toml",
        "groove = [\"230 degC\", \"180 degC\", \"150 degC\"]",
        "groove = [\"230 degC\"]",
    );
    assert!(error_of(&dir).contains("temperatures.groove"));
}

/// `numerics.muscl_transport` selects the film solver's Couette transport; absent, it is on (MUSCL), and a
/// value that is not a boolean names the key.
#[test]
fn muscl_transport_key_selects_the_transport() {
    use topo::physics::reynolds::Transport;
    use topo::pipeline::simulate::build_model;
    let transport = |dir: &Path| {
        let cfg = ModelConfig::load(dir).unwrap();
        build_model(&cfg, &cfg.load_map[0], 0.4e-6).unwrap().params.transport
    };
    assert_eq!(transport(&pipelines()), Transport::Muscl);
    let (_d, dir) = edited("simulate.toml", "muscl_transport = true", "muscl_transport = false");
    assert_eq!(transport(&dir), Transport::Upwind);
    let (_d, dir) = edited("simulate.toml", "muscl_transport = true", "");
    assert_eq!(transport(&dir), Transport::Muscl);
    let (_d, dir) = edited("simulate.toml", "muscl_transport = true", "muscl_transport = \"yes\"");
    assert!(error_of(&dir).contains("muscl_transport"), "{}", error_of(&dir));
}
