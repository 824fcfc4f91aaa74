//! The model's levers a calibration may move: each a key of the model files (set through an [`Overlay`]),
//! with its physical bounds and the unit it is written in.
use crate::pipeline::simulate::overlay::Overlay;
use crate::units::{parse_quantity, Dimension};
use std::path::Path;

/// One lever: a named key of the model files and its physical range.
#[derive(Debug, Clone, PartialEq)]
pub struct Lever {
    /// The name on the command line (`z`, `psi_gap_top`, …).
    pub name: String,
    /// Key path below the file stem, e.g. `["ringpack", "ring", "top", "psi_end_gap"]`.
    pub path: Vec<String>,
    /// Physical lower bound, SI.
    pub lower: f64,
    /// Physical upper bound, SI.
    pub upper: f64,
    /// Value when the key is absent from the model files, SI.
    pub default: f64,
    /// How the value is written: `None` a plain number, else a unit the config reader accepts and its factor
    /// from SI (`("um", 1e6)`).
    pub unit: Option<(&'static str, f64)>,
    /// The value's dimension (for reading it back from the files).
    pub dimension: Dimension,
    /// What it is, for tables and messages.
    pub description: &'static str,
}

impl Lever {
    /// The lever's value as the overlay writes it.
    pub fn toml_value(&self, si: f64) -> toml::Value {
        match self.unit {
            None => toml::Value::Float(si),
            Some((unit, f)) => toml::Value::String(format!("{} {unit}", si * f)),
        }
    }

    /// Put `si` into `overlay`.
    pub fn set(&self, overlay: &mut Overlay, si: f64) {
        let path: Vec<&str> = self.path.iter().map(String::as_str).collect();
        overlay.set(&path, self.toml_value(si));
    }

    /// The lever's value in the model files of `dir` (with `overlay` applied), else its default, SI.
    ///
    /// # Errors
    /// A message naming the file and key when the value there cannot be read.
    pub fn current(&self, dir: &Path, overlay: Option<&Overlay>) -> Result<f64, String> {
        let file = format!("{}.toml", self.path[0]);
        let path = dir.join(&file);
        let mut table = crate::units::read_toml(&path).map_err(|e| e.to_string())?;
        if let Some(o) = overlay {
            o.apply(&self.path[0], &path, &mut table).map_err(|e| e.to_string())?;
        }
        // walk the key path; an array of tables (`[[ring]]`) is entered by the element's `name`
        let root = toml::Value::Table(table);
        let mut v = Some(&root);
        for key in &self.path[1..] {
            v = match v {
                Some(toml::Value::Table(t)) => t.get(key),
                Some(toml::Value::Array(items)) => items
                    .iter()
                    .find(|it| it.get("name").and_then(|n| n.as_str()) == Some(key.as_str())),
                _ => None,
            };
        }
        let key = self.path.join(".");
        match v {
            None => Ok(self.default),
            Some(toml::Value::Float(x)) => Ok(*x),
            Some(toml::Value::Integer(x)) => Ok(*x as f64),
            Some(toml::Value::String(s)) => {
                parse_quantity(&key, s, self.dimension).map_err(|e| format!("{}: {e}", path.display()))
            }
            Some(other) => Err(format!("{}: {key}: cannot read {other} as a number", path.display())),
        }
    }
}

/// Discharge coefficient bounds (thesis 3.5: 0.2 ≤ ψ ≤ 1).
const PSI: (f64, f64) = (0.2, 1.0);

/// Bounds of a leak area of the effect library, m² (0 … 5 mm²).
const LEAK_AREA: (f64, f64) = (0.0, 5e-6);

/// The levers a model with rings `rings` (names from `ringpack.toml`, top first) offers, in a fixed order:
/// `z`; per ring `psi_gap_<ring>`, `psi_upper_<ring>`, `psi_lower_<ring>`; `psi_crevice`, `psi_drain`,
/// `flank_leak_height`; `boundary_friction`, `viscosity_factor`, `sigma_scale`; then the parameters of the
/// effect library's gas paths (issue 16 §1, pipelines/LEVERS.md): `bore_leak_area`,
/// `bore_leak_area_per_load`, `bore_psi`, `bore_leak_area_second`, `bore_leak_area_per_load_second`,
/// `bore_psi_second`, `reverse_blowby_area`, `reverse_blowby_psi`. An effect's lever is a key of its table
/// (`simulate.effects.bore_distortion`, `simulate.effects.reverse_blowby`): setting it through an overlay
/// creates the table and so switches the effect on (a `bore_distortion = false` in the file is replaced by
/// the table); its other parameters keep their defaults (areas 0, ψ 0.65). Absent from the files, the
/// effect is off and the lever reads as its default.
pub fn library(rings: &[String]) -> Vec<Lever> {
    let num = |name: &str, path: &[&str], lower, upper, default, description| Lever {
        name: name.to_string(),
        path: path.iter().map(|s| s.to_string()).collect(),
        lower,
        upper,
        default,
        unit: None,
        dimension: Dimension::Dimensionless,
        description,
    };
    // z of the blend law T_ring = T_liner + z (T_groove − T_liner): 0 ≤ z ≤ 1 keeps T_liner ≤ T_ring ≤ T_groove
    // (thesis 3.3's constraint)
    let mut out = vec![num(
        "z",
        &["simulate", "effects", "ring_temperature_z"],
        0.0,
        1.0,
        0.5,
        "ring temperature multiplier (end-gap thermal law, thesis 3.3)",
    )];
    for r in rings {
        for (short, key, what) in [
            (
                "gap",
                "psi_end_gap",
                "end-gap discharge coefficient ψ (thesis 2.20, 3.5)",
            ),
            (
                "upper",
                "psi_upper_flank",
                "upper-flank discharge coefficient ψ (thesis 2.20, 3.5)",
            ),
            (
                "lower",
                "psi_lower_flank",
                "lower-flank discharge coefficient ψ (thesis 2.20, 3.5)",
            ),
        ] {
            out.push(num(
                &format!("psi_{short}_{r}"),
                &["ringpack", "ring", r, key],
                PSI.0,
                PSI.1,
                0.65,
                what,
            ));
        }
    }
    out.push(num(
        "psi_crevice",
        &["ringpack", "gas", "crevice_psi"],
        PSI.0,
        PSI.1,
        0.65,
        "discharge coefficient of the crevice inlet, cylinder → top land",
    ));
    out.push(num(
        "psi_drain",
        &["ringpack", "gas", "oil_ring_drain_psi"],
        PSI.0,
        PSI.1,
        0.65,
        "discharge coefficient of the 3rd land's path to the crankcase",
    ));
    out.push(Lever {
        unit: Some(("um", 1e6)),
        dimension: Dimension::Length,
        // a seated lapped flank leaks through some 0.01–0.1 µm (Namazian & Heywood, SAE 820088: a few % of the
        // gap's flow); 1 µm is an open flank
        ..num(
            "flank_leak_height",
            &["ringpack", "gas", "flank_leak_height"],
            0.005e-6,
            1.0e-6,
            0.02e-6,
            "equivalent leak height of a seated flank",
        )
    });
    out.push(num(
        "boundary_friction",
        &["simulate", "wear", "boundary_friction"],
        0.02,
        0.25,
        0.1,
        "asperity (boundary) friction coefficient (thesis 2.27)",
    ));
    out.push(num(
        "viscosity_factor",
        &["simulate", "friction", "viscosity_factor"],
        0.3,
        2.0,
        1.0,
        "factor on the film viscosity (shear-thinning stand-in)",
    ));
    out.push(num(
        "sigma_scale",
        &["simulate", "friction", "sigma_scale"],
        0.3,
        3.0,
        1.0,
        "factor on the composite roughness σ of film and contact",
    ));
    // the effect library's gas paths: a leak of up to 5 mm² (the order of the top ring's end gap area,
    // 0.3–0.7 mm², times a few: a loss of sealing beyond it is a broken ring, not a distorted bore)
    let area = |name: &str, path: &[&str], description| Lever {
        unit: Some(("mm2", 1e6)),
        dimension: Dimension::Area,
        ..num(name, path, LEAK_AREA.0, LEAK_AREA.1, 0.0, description)
    };
    let bore = ["simulate", "effects", "bore_distortion"];
    let key = |k: &'static str| -> Vec<&str> { bore.iter().copied().chain([k]).collect() };
    out.push(area(
        "bore_leak_area",
        &key("leak_area"),
        "bore distortion: top land <-> 2nd land leak area at no load (A0)",
    ));
    out.push(area(
        "bore_leak_area_per_load",
        &key("leak_area_per_load"),
        "bore distortion: top-ring leak area added per unit load fraction (A1)",
    ));
    out.push(num(
        "bore_psi",
        &key("psi"),
        PSI.0,
        PSI.1,
        0.65,
        "bore distortion: discharge coefficient ψ of the top-ring leak",
    ));
    out.push(area(
        "bore_leak_area_second",
        &key("second_leak_area"),
        "bore distortion: 2nd land <-> 3rd land leak area at no load (A0)",
    ));
    out.push(area(
        "bore_leak_area_per_load_second",
        &key("second_leak_area_per_load"),
        "bore distortion: 2nd-ring leak area added per unit load fraction (A1)",
    ));
    out.push(num(
        "bore_psi_second",
        &key("second_psi"),
        PSI.0,
        PSI.1,
        0.65,
        "bore distortion: discharge coefficient ψ of the 2nd-ring leak",
    ));
    out.push(area(
        "reverse_blowby_area",
        &["simulate", "effects", "reverse_blowby", "area"],
        "reverse blow-by: area of the one-way path 2nd land -> top land",
    ));
    out.push(num(
        "reverse_blowby_psi",
        &["simulate", "effects", "reverse_blowby", "psi"],
        PSI.0,
        PSI.1,
        0.65,
        "reverse blow-by: discharge coefficient ψ of the one-way path",
    ));
    out
}

/// The levers named in `names` (comma-separated on the command line), from [`library`].
///
/// # Errors
/// A message listing the levers there are when a name is unknown or repeated.
pub fn select(library: &[Lever], names: &[String]) -> Result<Vec<Lever>, String> {
    let mut out: Vec<Lever> = Vec::new();
    for n in names {
        let n = n.trim();
        let l = library.iter().find(|l| l.name == n).ok_or_else(|| {
            format!(
                "--params: no lever {n:?}; the model has {}",
                library.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
            )
        })?;
        if out.iter().any(|o| o.name == l.name) {
            return Err(format!("--params: {n:?} named twice"));
        }
        out.push(l.clone());
    }
    Ok(out)
}
