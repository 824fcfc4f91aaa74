//! The optional `bench.toml` of a bench folder: which rings the friction channel sees, measured
//! temperatures per load point, known noise levels, the crank-angle convention. Unknown keys are errors.
//!
//! ```toml
//! friction = ["top"]            # or "pack" (default): the rings the floating liner's force belongs to
//! crank_range = "-360..360"     # or "0..720": the range the trace files' crank angles lie in
//! firing_tdc_deg = 0.0          # where firing TDC lies in that range (default 0)
//! [noise]                       # white-noise standard deviations where known (else estimated from the data)
//! blowby_rel = 0.015            # relative, of each load point's blow-by
//! p2_bar = 0.07
//! pcyl_bar = 0.10
//! friction_N = 3.0
//! [[temperatures]]              # where measured; each value with its unit ("K" or "degC")
//! load_point = 4
//! groove_top = "215 degC"
//! groove_second = "160 degC"
//! liner_top = "190 degC"
//! liner_bottom = "120 degC"
//! ```
use super::BenchError;
use crate::units::{parse_quantity, Dimension};
use serde::Deserialize;
use std::path::Path;

/// A piston ring whose friction the floating liner sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Ring {
    /// The top compression ring.
    Top,
    /// The second ring.
    Second,
    /// The oil-control ring.
    Oil,
}

impl Ring {
    /// The name used in `bench.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Ring::Top => "top",
            Ring::Second => "second",
            Ring::Oil => "oil",
        }
    }
}

/// Which rings the friction channel's force belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrictionRings {
    /// The whole pack (the default).
    Pack,
    /// These rings only (sorted top to bottom, no repeats, not empty).
    Rings(Vec<Ring>),
}

/// The crank-angle convention of the trace files. Inside topo, and in [`super::Trace`], firing TDC is 0 and
/// the cycle runs over [−360°, 360°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrankConvention {
    /// Lowest angle of the files' range, degrees: −360 (range [−360°, 360°)) or 0 (range [0°, 720°)).
    pub range_start_deg: f64,
    /// The files' angle of firing TDC, degrees, inside their range.
    pub firing_tdc_deg: f64,
}

impl Default for CrankConvention {
    fn default() -> Self {
        CrankConvention {
            range_start_deg: -360.0,
            firing_tdc_deg: 0.0,
        }
    }
}

impl CrankConvention {
    /// The files' range as text, e.g. `[-360, 360)`.
    pub fn range_text(&self) -> String {
        format!("[{}, {})", self.range_start_deg, self.range_start_deg + 720.0)
    }
}

/// Noise standard deviations given in `bench.toml` (SI: Pa, N; blow-by relative).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GivenNoise {
    /// Blow-by, relative to each load point's value.
    pub blowby_rel: Option<f64>,
    /// 2nd-land pressure, Pa.
    pub second_land: Option<f64>,
    /// Cylinder pressure, Pa.
    pub cylinder: Option<f64>,
    /// Friction force, N.
    pub friction: Option<f64>,
}

/// Temperatures measured at one load point, K (each optional).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadPointTemperatures {
    /// The bench's load-point number.
    pub load_point: u32,
    /// Top-ring groove, K.
    pub groove_top: Option<f64>,
    /// 2nd-ring groove, K.
    pub groove_second: Option<f64>,
    /// Liner at the top ring's TDC position, K.
    pub liner_top: Option<f64>,
    /// Liner at the bottom of the ring travel, K.
    pub liner_bottom: Option<f64>,
}

/// The contents of `bench.toml` (defaults when the file is absent).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// The rings the friction channel sees.
    pub friction_rings: FrictionRings,
    /// The trace files' crank-angle convention.
    pub crank: CrankConvention,
    /// Known noise levels.
    pub noise: GivenNoise,
    /// Measured temperatures, sorted by load point.
    pub temperatures: Vec<LoadPointTemperatures>,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            friction_rings: FrictionRings::Pack,
            crank: CrankConvention::default(),
            noise: GivenNoise::default(),
            temperatures: Vec::new(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileToml {
    friction: Option<toml::Value>,
    crank_range: Option<String>,
    firing_tdc_deg: Option<f64>,
    noise: Option<NoiseToml>,
    temperatures: Option<Vec<TemperaturesToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoiseToml {
    blowby_rel: Option<f64>,
    p2_bar: Option<f64>,
    pcyl_bar: Option<f64>,
    #[serde(rename = "friction_N")]
    friction_n: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TemperaturesToml {
    load_point: i64,
    groove_top: Option<String>,
    groove_second: Option<String>,
    liner_top: Option<String>,
    liner_bottom: Option<String>,
}

/// Read `bench.toml` (`path`); every error names the file and the key.
pub(crate) fn read_bench_toml(path: &Path) -> Result<BenchConfig, BenchError> {
    let text = std::fs::read_to_string(path).map_err(|source| BenchError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_bench_toml(&text).map_err(|detail| BenchError::Config {
        file: path.to_path_buf(),
        detail,
    })
}

fn parse_bench_toml(text: &str) -> Result<BenchConfig, String> {
    let raw: FileToml = toml::from_str(text).map_err(|e| {
        format!(
            "{} (known keys: friction, crank_range, firing_tdc_deg, [noise] blowby_rel/p2_bar/pcyl_bar/friction_N, \
             [[temperatures]] load_point/groove_top/groove_second/liner_top/liner_bottom)",
            e.to_string().trim_end()
        )
    })?;
    let friction_rings = match raw.friction {
        None => FrictionRings::Pack,
        Some(v) => friction_rings(&v)?,
    };
    let range_start_deg = match raw.crank_range.as_deref().map(str::trim) {
        None | Some("-360..360") => -360.0,
        Some("0..720") => 0.0,
        Some(other) => {
            return Err(format!(
                "crank_range: {other:?}: use \"-360..360\" (the default) or \"0..720\""
            ))
        }
    };
    let firing_tdc_deg = raw.firing_tdc_deg.unwrap_or(0.0);
    if !(firing_tdc_deg.is_finite() && firing_tdc_deg >= range_start_deg && firing_tdc_deg < range_start_deg + 720.0) {
        return Err(format!(
            "firing_tdc_deg: {firing_tdc_deg} must lie in the crank range [{range_start_deg}, {})",
            range_start_deg + 720.0
        ));
    }
    let noise = match raw.noise {
        None => GivenNoise::default(),
        Some(n) => GivenNoise {
            blowby_rel: sigma(
                "noise.blowby_rel",
                n.blowby_rel,
                1.0,
                0.5,
                "a fraction, e.g. 0.015 for 1.5 %",
            )?,
            second_land: sigma("noise.p2_bar", n.p2_bar, 1e5, 10.0, "bar")?,
            cylinder: sigma("noise.pcyl_bar", n.pcyl_bar, 1e5, 20.0, "bar")?,
            friction: sigma("noise.friction_N", n.friction_n, 1.0, 1000.0, "N")?,
        },
    };
    let mut temperatures = Vec::new();
    for (i, t) in raw.temperatures.unwrap_or_default().into_iter().enumerate() {
        let at = |key: &str| format!("temperatures[{i}].{key}");
        if t.load_point < 1 || t.load_point > u32::MAX as i64 {
            return Err(format!(
                "{}: {} must be a load-point number >= 1",
                at("load_point"),
                t.load_point
            ));
        }
        let lp = t.load_point as u32;
        if temperatures.iter().any(|x: &LoadPointTemperatures| x.load_point == lp) {
            return Err(format!(
                "{}: load point {lp} has two [[temperatures]] entries",
                at("load_point")
            ));
        }
        let temp = |key: &str, v: Option<String>| -> Result<Option<f64>, String> {
            let Some(s) = v else { return Ok(None) };
            let k = at(key);
            let kelvin = parse_quantity(&k, &s, Dimension::Temperature).map_err(|e| e.to_string())?;
            // Oil-wetted engine parts: above freezing, below the oil's flash point region.
            if !(250.0..=700.0).contains(&kelvin) {
                return Err(format!("{k}: {s:?} = {kelvin:.1} K is outside 250..700 K"));
            }
            Ok(Some(kelvin))
        };
        temperatures.push(LoadPointTemperatures {
            load_point: lp,
            groove_top: temp("groove_top", t.groove_top)?,
            groove_second: temp("groove_second", t.groove_second)?,
            liner_top: temp("liner_top", t.liner_top)?,
            liner_bottom: temp("liner_bottom", t.liner_bottom)?,
        });
    }
    temperatures.sort_by_key(|t| t.load_point);
    Ok(BenchConfig {
        friction_rings,
        crank: CrankConvention {
            range_start_deg,
            firing_tdc_deg,
        },
        noise,
        temperatures,
    })
}

/// A noise σ in the file's unit, checked to (0, max], returned in SI (× `to_si`).
fn sigma(key: &str, v: Option<f64>, to_si: f64, max: f64, unit: &str) -> Result<Option<f64>, String> {
    match v {
        None => Ok(None),
        Some(x) if x.is_finite() && x > 0.0 && x <= max => Ok(Some(x * to_si)),
        Some(x) => Err(format!("{key}: {x} must be in (0, {max}] ({unit})")),
    }
}

fn friction_rings(v: &toml::Value) -> Result<FrictionRings, String> {
    let help = "use \"pack\" or a list of rings from \"top\", \"second\", \"oil\", e.g. [\"top\"]";
    match v {
        toml::Value::String(s) if s == "pack" => Ok(FrictionRings::Pack),
        toml::Value::Array(items) => {
            let mut rings = Vec::new();
            for item in items {
                let ring = match item.as_str() {
                    Some("top") => Ring::Top,
                    Some("second") => Ring::Second,
                    Some("oil") => Ring::Oil,
                    _ => return Err(format!("friction: {item} is not a ring: {help}")),
                };
                if rings.contains(&ring) {
                    return Err(format!("friction: {:?} appears twice", ring.name()));
                }
                rings.push(ring);
            }
            if rings.is_empty() {
                return Err(format!("friction: empty list: {help}"));
            }
            rings.sort();
            Ok(FrictionRings::Rings(rings))
        }
        other => Err(format!("friction: {other}: {help}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_file_reads_with_units_converted() {
        let c = parse_bench_toml(
            "friction = [\"second\", \"top\"]\ncrank_range = \"0..720\"\nfiring_tdc_deg = 360\n\
             [noise]\np2_bar = 0.07\nfriction_N = 3\n\
             [[temperatures]]\nload_point = 2\ngroove_top = \"200 degC\"\nliner_bottom = \"400 K\"\n",
        )
        .unwrap();
        assert_eq!(c.friction_rings, FrictionRings::Rings(vec![Ring::Top, Ring::Second]));
        assert_eq!(c.crank.range_start_deg, 0.0);
        assert_eq!(c.crank.firing_tdc_deg, 360.0);
        assert!((c.noise.second_land.unwrap() - 7000.0).abs() < 1e-9);
        assert_eq!(c.noise.friction, Some(3.0));
        assert_eq!(c.noise.cylinder, None);
        let t = c.temperatures[0];
        assert_eq!(t.load_point, 2);
        assert!((t.groove_top.unwrap() - 473.15).abs() < 1e-9);
        assert_eq!(t.liner_bottom, Some(400.0));
        assert_eq!(t.liner_top, None);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        for (text, needle) in [
            ("frictoin = \"pack\"\n", "frictoin"),
            ("[noise]\np2 = 0.07\n", "p2"),
            ("friction = [\"middle\"]\n", "friction"),
            ("crank_range = \"0..360\"\n", "crank_range"),
            ("[noise]\npcyl_bar = -1\n", "noise.pcyl_bar"),
            (
                "[[temperatures]]\nload_point = 1\nliner_top = \"90 bar\"\n",
                "temperatures[0].liner_top",
            ),
            ("firing_tdc_deg = 400\n", "firing_tdc_deg"),
        ] {
            let e = parse_bench_toml(text).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
