//! Bench data as the simulator's inputs: the load map from `blowby.csv`'s speed and load, and a load
//! point's measured cylinder pressure as a [`MeasuredTrace`].
use super::{BenchData, BenchError};
use crate::physics::cylinder::{MeasuredTrace, TraceOptions};
use crate::physics::gas::{normal_volume_flow, GasProperties};
use crate::pipeline::simulate::config::LoadPoint;

/// Normal temperature of the bench's blow-by (`blowby.csv`: l/min at 0 °C and 1.01325 bar), K.
pub const BLOWBY_NORMAL_TEMPERATURE: f64 = 273.15;
/// Normal pressure of the bench's blow-by, Pa.
pub const BLOWBY_NORMAL_PRESSURE: f64 = 101_325.0;

/// A simulated blow-by mass flow (kg/s) as the bench measures it: m³/s at 0 °C and 1.01325 bar.
pub fn bench_blowby(mass_flow: f64, gas: &GasProperties) -> f64 {
    normal_volume_flow(mass_flow, gas, BLOWBY_NORMAL_TEMPERATURE, BLOWBY_NORMAL_PRESSURE)
}

impl BenchData {
    /// The bench's operating points as the simulator's load map, one [`LoadPoint`] per row of
    /// `blowby.csv` in load-point order; `index` is the bench's load-point number (so case names and
    /// summary rows match the bench's numbering). `trace` is `None`: the measured pressure is in memory,
    /// see [`BenchData::cylinder_trace`].
    ///
    /// # Errors
    /// [`BenchError::Conversion`] when the folder has no blow-by file (it holds the speeds and loads).
    pub fn load_map(&self) -> Result<Vec<LoadPoint>, BenchError> {
        let blowby = self.blowby.as_ref().ok_or_else(|| BenchError::Conversion {
            dir: self.dir.clone(),
            detail: "no blowby.csv (or .parquet): its rpm and load_pct columns define the load map; add it or \
                     give a loadmap.toml"
                .into(),
        })?;
        Ok(blowby
            .points
            .iter()
            .map(|p| LoadPoint {
                index: p.load_point as usize,
                speed: p.speed,
                load: p.load,
                trace: None,
                // the bench gives no temperatures: the model's engine.toml ones
                groove: None,
                liner_top: None,
                liner_bottom: None,
            })
            .collect())
    }

    /// The measured cylinder pressure of `load_point` as the simulator's cylinder model (`combustion.model
    /// = "trace"`): resampled and given a gas temperature as `options` says ([`MeasuredTrace`]).
    ///
    /// # Errors
    /// [`BenchError::Conversion`] when there is no `pcyl` channel or no trace for `load_point`, or when the
    /// cylinder model rejects `options`.
    pub fn cylinder_trace(&self, load_point: u32, options: &TraceOptions) -> Result<MeasuredTrace, BenchError> {
        let conversion = |detail: String| BenchError::Conversion {
            dir: self.dir.clone(),
            detail,
        };
        let set = self
            .cylinder
            .as_ref()
            .ok_or_else(|| conversion("no pcyl.csv (or .parquet): the measured cylinder pressure is needed".into()))?;
        let trace = set.trace(load_point).ok_or_else(|| {
            conversion(format!(
                "{}: no trace for load point {load_point}",
                set.source.display()
            ))
        })?;
        let bar: Vec<f64> = trace.values.iter().map(|p| p / 1e5).collect();
        MeasuredTrace::from_samples(&trace.angles_deg(), &bar, options)
            .map_err(|e| conversion(format!("{}: load point {load_point}: {e}", set.source.display())))
    }
}
