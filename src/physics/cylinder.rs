//! Cylinder pressure and gas temperature over the four-stroke cycle: the [`CylinderPressure`] interface,
//! a single-zone Wiebe heat-release model ([`Wiebe`]) and a measured trace read from CSV ([`MeasuredTrace`]).
//!
//! Conventions: crank angle phi in radians, phi = 0 at firing TDC, period 4π (720°); any phi is accepted and
//! wrapped. The closed part of the cycle runs from the BDC before firing (phi = −π) to the BDC after it
//! (phi = +π). The gas-exchange strokes (π..3π) are at the BDC pressure (the model's simplification; the
//! blow-down at phi = π is instantaneous, i.e. one table interval wide). Pressures absolute, Pa; temperatures K.
//!
//! Temperature: ideal gas with the trapped mass m = p_bdc V_bdc / (R T_bdc) in the closed part,
//! T = p V / (m R); during the exhaust stroke the gas left after an isentropic blow-down from the state at
//! phi = π to p_bdc; during the intake stroke T_bdc.
use super::kinematics::SliderCrank;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Cylinder pressure and bulk gas temperature as functions of crank angle (the simulator's only view of
/// combustion).
pub trait CylinderPressure: Send + Sync {
    /// Absolute cylinder pressure, Pa, at crank angle `phi` (rad, 0 = firing TDC, period 4π).
    fn pressure(&self, phi: f64) -> f64;
    /// Bulk gas temperature, K, at crank angle `phi` (rad, 0 = firing TDC, period 4π).
    fn temperature(&self, phi: f64) -> f64;
}

/// A cylinder model could not be built: bad parameters or a bad trace file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CylinderError {
    /// A model parameter is outside its physical range.
    #[error("cylinder model: {field}: {detail}")]
    Parameter {
        /// The parameter (field name of [`WiebeParams`] / [`CylinderGeometry`]).
        field: &'static str,
        /// What is wrong and what is allowed.
        detail: String,
    },
    /// The trace file could not be read.
    #[error("{path}: cannot read pressure trace: {source}")]
    Io {
        /// The CSV file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A data row is malformed.
    #[error("{path}:{line}: {detail}")]
    BadRow {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and the expected form.
        detail: String,
    },
    /// The trace as a whole is unusable (too short, does not cover a cycle).
    #[error("{path}: {detail}")]
    Trace {
        /// The CSV file (or `<samples>` for in-memory data).
        path: PathBuf,
        /// What is wrong and the fix.
        detail: String,
    },
}

/// Engine geometry for the cylinder volume: V(phi) = V_c + (π/4) B² z(phi), V_c = V_d / (CR − 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderGeometry {
    /// Bore B, m.
    pub bore: f64,
    /// Crank radius r (half the stroke), m.
    pub crank_radius: f64,
    /// Connecting-rod length, m.
    pub conrod: f64,
    /// Compression ratio CR = V_bdc / V_tdc (> 1).
    pub compression_ratio: f64,
}

impl Default for CylinderGeometry {
    /// physics.md's default heavy-duty engine: bore 130 mm, stroke 160 mm, conrod 255 mm, CR 17.5.
    fn default() -> Self {
        CylinderGeometry {
            bore: 0.130,
            crank_radius: 0.080,
            conrod: 0.255,
            compression_ratio: 17.5,
        }
    }
}

/// Checked geometry with its crank (zero pin offset; the volume only needs z(phi)).
#[derive(Debug, Clone, Copy)]
struct Volume {
    crank: SliderCrank,
    piston_area: f64,
    clearance: f64,
}

impl Volume {
    fn new(g: &CylinderGeometry) -> Result<Self, CylinderError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(g.bore) {
            return Err(param("bore", format!("{} m must be > 0", g.bore)));
        }
        if !(g.compression_ratio.is_finite() && g.compression_ratio > 1.0) {
            return Err(param(
                "compression_ratio",
                format!("{} must be > 1", g.compression_ratio),
            ));
        }
        let crank = SliderCrank::new(g.crank_radius, g.conrod, 0.0, 1.0)
            .map_err(|e| param("crank_radius/conrod", e.to_string()))?;
        let piston_area = PI / 4.0 * g.bore * g.bore;
        let clearance = piston_area * crank.stroke() / (g.compression_ratio - 1.0);
        Ok(Volume {
            crank,
            piston_area,
            clearance,
        })
    }
    fn v(&self, phi: f64) -> f64 {
        self.clearance + self.piston_area * self.crank.position(phi)
    }
    /// dV/dphi, m³/rad (omega = 1 so velocity is dz/dphi).
    fn dv(&self, phi: f64) -> f64 {
        self.piston_area * self.crank.velocity(phi)
    }
}

fn param(field: &'static str, detail: String) -> CylinderError {
    CylinderError::Parameter { field, detail }
}

/// Parameters of the single-zone Wiebe model. Angles in radians after firing TDC, energies J, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WiebeParams {
    /// Engine geometry.
    pub geometry: CylinderGeometry,
    /// Pressure at the BDC before compression (and during gas exchange), Pa abs.
    pub p_bdc: f64,
    /// Gas temperature at that BDC, K.
    pub t_bdc: f64,
    /// Polytropic exponent γ of compression and expansion (used as the ratio of specific heats).
    pub gamma: f64,
    /// Specific gas constant R, J/(kg K).
    pub gas_constant: f64,
    /// Start of heat release, rad after firing TDC (negative = before TDC).
    pub start: f64,
    /// Combustion duration, rad (> 0).
    pub duration: f64,
    /// Heat released per cycle at full load, J.
    pub heat_full_load: f64,
    /// Load as a fraction of full load (heat released = load × heat_full_load); 0 gives the motored cycle.
    pub load: f64,
    /// Wiebe efficiency parameter a (burnt fraction 1 − e^−a at the end of combustion).
    pub wiebe_a: f64,
    /// Wiebe shape parameter m.
    pub wiebe_m: f64,
    /// Table spacing over the 720° cycle, rad (the ODE takes finer sub-steps during combustion).
    pub resolution: f64,
}

impl Default for WiebeParams {
    /// physics.md's default engine at full load: CR 17.5, p_bdc 3.2 bar, γ 1.33, start −6° ATDC,
    /// duration 50°, 8 kJ/cycle, which physics.md says "peaks near 200 bar at ~10 deg ATDC". physics.md
    /// gives no Wiebe a, m: a = 5 (99.3 % burnt) and m = 1 give 186 bar at 9.7° ATDC; the SI-engine
    /// m = 2 would give only 147 bar at 3° ATDC (slow start, 50 % burnt at 20° ATDC). T_bdc 340 K and
    /// R 287 J/(kg K) (air) are our assumptions (boosted, intercooled intake with residual gas); they
    /// only affect the temperature, not the pressure.
    fn default() -> Self {
        WiebeParams {
            geometry: CylinderGeometry::default(),
            p_bdc: 3.2e5,
            t_bdc: 340.0,
            gamma: 1.33,
            gas_constant: 287.0,
            start: (-6.0f64).to_radians(),
            duration: 50.0f64.to_radians(),
            heat_full_load: 8000.0,
            load: 1.0,
            wiebe_a: 5.0,
            wiebe_m: 1.0,
            resolution: 0.1f64.to_radians(),
        }
    }
}

/// Periodic table of p and T on a uniform grid over [−π, 3π).
#[derive(Debug, Clone)]
struct Table {
    p: Vec<f64>,
    t: Vec<f64>,
    step: f64,
}

impl Table {
    /// Linear interpolation, periodic with 4π.
    fn interp(&self, v: &[f64], phi: f64) -> f64 {
        let n = v.len();
        let s = (phi + PI).rem_euclid(4.0 * PI) / self.step;
        let i = (s.floor() as usize).min(n - 1);
        let f = s - i as f64;
        let j = if i + 1 == n { 0 } else { i + 1 };
        v[i] * (1.0 - f) + v[j] * f
    }
}

/// Fill the gas-exchange part (phi in [π, 3π)) of a table and the temperatures of the whole cycle from the
/// closed-part pressures `p[0..=i_evo]` (i_evo is the index of phi = π).
fn fill_open_and_temperature(table: &mut Table, vol: &Volume, p_bdc: f64, t_bdc: f64, r: f64, gamma: f64) {
    let n = table.p.len();
    let i_evo = (n / 2).min(n - 1);
    let mass = p_bdc * vol.v(-PI) / (r * t_bdc);
    let p_evo = table.p[i_evo];
    let t_evo = p_evo * vol.v(PI) / (mass * r);
    // Isentropic blow-down of the gas left in the cylinder to p_bdc.
    let t_exhaust = t_evo * (p_bdc / p_evo).powf((gamma - 1.0) / gamma);
    for i in 0..n {
        let phi = -PI + i as f64 * table.step;
        if i <= i_evo {
            table.t[i] = table.p[i] * vol.v(phi) / (mass * r);
        } else {
            table.p[i] = p_bdc;
            table.t[i] = if phi < 2.0 * PI { t_exhaust } else { t_bdc };
        }
    }
}

/// Single-zone first-law cylinder with Wiebe heat release (Heywood, Internal Combustion Engine
/// Fundamentals, eq. 9.25 form): dp/dphi = (γ−1)/V dQ/dphi − γ p/V dV/dphi, RK4 from the BDC at p_bdc,
/// x_b = 1 − exp(−a ((phi − phi_0)/Δphi)^(m+1)). Tabulated once; queries interpolate linearly, periodically.
#[derive(Debug, Clone)]
pub struct Wiebe {
    params: WiebeParams,
    vol: Volume,
    table: Table,
}

impl Wiebe {
    /// Integrate the cycle and tabulate it.
    ///
    /// # Errors
    /// [`CylinderError::Parameter`] naming the field when a parameter is non-finite or out of range
    /// (pressures, temperatures, R, duration, resolution > 0; γ > 1; load >= 0; a > 0, m > −1).
    pub fn new(params: WiebeParams) -> Result<Self, CylinderError> {
        let vol = Volume::new(&params.geometry)?;
        let pos = |x: f64| x.is_finite() && x > 0.0;
        for (f, v) in [
            ("p_bdc", params.p_bdc),
            ("t_bdc", params.t_bdc),
            ("gas_constant", params.gas_constant),
            ("duration", params.duration),
            ("resolution", params.resolution),
            ("wiebe_a", params.wiebe_a),
        ] {
            if !pos(v) {
                return Err(param(f, format!("{v} must be finite and > 0")));
            }
        }
        if !(params.gamma.is_finite() && params.gamma > 1.0) {
            return Err(param("gamma", format!("{} must be > 1", params.gamma)));
        }
        if !(params.load.is_finite() && params.load >= 0.0) || !(params.heat_full_load.is_finite()) {
            return Err(param(
                "load",
                format!(
                    "{} (heat {} J) must be finite and >= 0",
                    params.load, params.heat_full_load
                ),
            ));
        }
        if !(params.wiebe_m.is_finite() && params.wiebe_m > -1.0) {
            return Err(param("wiebe_m", format!("{} must be > -1", params.wiebe_m)));
        }
        if !params.start.is_finite() || params.start < -PI || params.start + params.duration > PI {
            return Err(param(
                "start",
                "combustion must lie between the BDCs (−180°..180°)".to_string(),
            ));
        }
        if params.resolution > 1f64.to_radians() {
            return Err(param(
                "resolution",
                format!("{} rad: use at most 1°", params.resolution),
            ));
        }
        // Whole number of table intervals per half cycle so that phi = π is a node.
        let half = (2.0 * PI / params.resolution).ceil() as usize;
        let step = 2.0 * PI / half as f64;
        let n = 2 * half;
        let mut table = Table {
            p: vec![0.0; n],
            t: vec![0.0; n],
            step,
        };
        let q = params.load * params.heat_full_load;
        let (g, a, m1) = (params.gamma, params.wiebe_a, params.wiebe_m + 1.0);
        let dq = |phi: f64| -> f64 {
            let y = (phi - params.start) / params.duration;
            if q == 0.0 || !(0.0..=1.0).contains(&y) {
                0.0
            } else {
                // d x_b / dphi of the Wiebe function.
                q * a * m1 / params.duration * y.powf(m1 - 1.0) * (-a * y.powf(m1)).exp()
            }
        };
        // Thesis-independent first law, single zone, ideal gas with constant γ.
        let rhs = |phi: f64, p: f64| -> f64 {
            let v = vol.v(phi);
            (g - 1.0) / v * dq(phi) - g * p / v * vol.dv(phi)
        };
        // Sub-steps: 200 per combustion duration at least, so short (near-instantaneous) burns are resolved.
        let sub_burn = ((step / (params.duration / 200.0)).ceil() as usize).max(1);
        let mut p = params.p_bdc;
        table.p[0] = p;
        for i in 0..half {
            let phi0 = -PI + i as f64 * step;
            let burning = phi0 + step > params.start && phi0 < params.start + params.duration;
            let nsub = if burning { sub_burn.max(4) } else { 4 };
            let h = step / nsub as f64;
            for k in 0..nsub {
                let x = phi0 + k as f64 * h;
                let k1 = rhs(x, p);
                let k2 = rhs(x + h / 2.0, p + h / 2.0 * k1);
                let k3 = rhs(x + h / 2.0, p + h / 2.0 * k2);
                let k4 = rhs(x + h, p + h * k3);
                p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            table.p[i + 1] = p;
        }
        fill_open_and_temperature(&mut table, &vol, params.p_bdc, params.t_bdc, params.gas_constant, g);
        Ok(Wiebe { params, vol, table })
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &WiebeParams {
        &self.params
    }

    /// Cylinder volume V(phi), m³.
    pub fn volume(&self, phi: f64) -> f64 {
        self.vol.v(phi)
    }

    /// Trapped mass m = p_bdc V_bdc / (R T_bdc), kg.
    pub fn trapped_mass(&self) -> f64 {
        self.params.p_bdc * self.vol.v(-PI) / (self.params.gas_constant * self.params.t_bdc)
    }

    /// Peak pressure (Pa) and its crank angle (rad ATDC) on the table grid.
    pub fn peak(&self) -> (f64, f64) {
        peak_of(&self.table)
    }
}

fn peak_of(t: &Table) -> (f64, f64) {
    let mut best = (f64::NEG_INFINITY, 0.0);
    for (i, &p) in t.p.iter().enumerate() {
        if p > best.0 {
            best = (p, -PI + i as f64 * t.step);
        }
    }
    best
}

impl CylinderPressure for Wiebe {
    fn pressure(&self, phi: f64) -> f64 {
        self.table.interp(&self.table.p, phi)
    }
    fn temperature(&self, phi: f64) -> f64 {
        self.table.interp(&self.table.t, phi)
    }
}

/// A measured cylinder-pressure trace (crank angle in degrees, 0 = firing TDC; pressure in bar absolute),
/// resampled periodically onto a uniform grid over 720°, with the temperature from the ideal gas
/// (trapped mass from the trace's pressure at the BDC before firing and a given T_bdc).
#[derive(Debug, Clone)]
pub struct MeasuredTrace {
    table: Table,
}

/// How a measured trace is turned into p(phi), T(phi): engine geometry (for the volume), the gas state at
/// the BDC before firing (T_bdc; the pressure is the trace's), gas properties and the output grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceOptions {
    /// Engine geometry.
    pub geometry: CylinderGeometry,
    /// Gas temperature at the BDC before firing, K (sets the trapped mass with the trace's pressure there).
    pub t_bdc: f64,
    /// Specific gas constant R, J/(kg K).
    pub gas_constant: f64,
    /// Isentropic exponent for the exhaust-stroke temperature (blow-down from the state at phi = π).
    pub gamma: f64,
    /// Output grid spacing over the 720° cycle, rad (<= 1°).
    pub resolution: f64,
}

impl Default for TraceOptions {
    /// physics.md's engine, T_bdc 340 K, R 287 J/(kg K), γ 1.33, 0.1° grid (as [`WiebeParams::default`]).
    fn default() -> Self {
        TraceOptions {
            geometry: CylinderGeometry::default(),
            t_bdc: 340.0,
            gas_constant: 287.0,
            gamma: 1.33,
            resolution: 0.1f64.to_radians(),
        }
    }
}

impl MeasuredTrace {
    /// Read a CSV file: two numeric columns `crank_deg, pressure_bar` (comma, semicolon, tab or spaces),
    /// an optional non-numeric header line, `#` comment lines and blank lines ignored. Angles strictly
    /// increasing and spanning a full cycle (720° including the step back to the first sample); samples
    /// beyond the first 720° are ignored. The output grid and temperature come from `options`.
    ///
    /// # Errors
    /// [`CylinderError::Io`], [`CylinderError::BadRow`] (file and line), [`CylinderError::Trace`].
    pub fn from_csv(path: &Path, options: &TraceOptions) -> Result<Self, CylinderError> {
        let text = std::fs::read_to_string(path).map_err(|source| CylinderError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut deg = Vec::new();
        let mut bar = Vec::new();
        let mut header_allowed = true;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let s = raw.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = s
                .split(|c: char| c == ',' || c == ';' || c == '\t' || c == ' ')
                .filter(|f| !f.is_empty())
                .collect();
            let nums: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
            if header_allowed && nums.iter().all(|x| x.is_none()) {
                header_allowed = false;
                continue;
            }
            header_allowed = false;
            let bad = |detail: String| CylinderError::BadRow {
                path: path.to_path_buf(),
                line,
                detail,
            };
            if fields.len() != 2 {
                return Err(bad(format!(
                    "expected 2 columns `crank_deg, pressure_bar`, found {}: {s:?}",
                    fields.len()
                )));
            }
            let (Some(a), Some(p)) = (nums[0], nums[1]) else {
                return Err(bad(format!(
                    "not a number in {s:?} (expected `crank_deg, pressure_bar`)"
                )));
            };
            if !a.is_finite() || !p.is_finite() || p <= 0.0 {
                return Err(bad(format!(
                    "angle {a} deg, pressure {p} bar: need finite values and an absolute pressure > 0"
                )));
            }
            if let Some(&last) = deg.last() {
                if a <= last {
                    return Err(bad(format!(
                        "crank angle {a} deg does not increase (previous {last} deg)"
                    )));
                }
            }
            deg.push(a);
            bar.push(p);
        }
        Self::build(path, &deg, &bar, options)
    }

    /// Build from in-memory samples (degrees, bar abs), same rules as [`MeasuredTrace::from_csv`].
    ///
    /// # Errors
    /// [`CylinderError::Trace`] or [`CylinderError::Parameter`].
    pub fn from_samples(
        crank_deg: &[f64],
        pressure_bar: &[f64],
        options: &TraceOptions,
    ) -> Result<Self, CylinderError> {
        let path = Path::new("<samples>");
        if crank_deg.len() != pressure_bar.len() {
            return Err(CylinderError::Trace {
                path: path.to_path_buf(),
                detail: format!("{} angles but {} pressures", crank_deg.len(), pressure_bar.len()),
            });
        }
        for i in 0..crank_deg.len() {
            let ok = crank_deg[i].is_finite() && pressure_bar[i].is_finite() && pressure_bar[i] > 0.0;
            if !ok || (i > 0 && crank_deg[i] <= crank_deg[i - 1]) {
                return Err(CylinderError::Trace {
                    path: path.to_path_buf(),
                    detail: format!("sample {i}: angles must increase and pressures be finite and > 0"),
                });
            }
        }
        Self::build(path, crank_deg, pressure_bar, options)
    }

    fn build(path: &Path, deg: &[f64], bar: &[f64], options: &TraceOptions) -> Result<Self, CylinderError> {
        let TraceOptions {
            geometry,
            t_bdc,
            gas_constant,
            gamma,
            resolution,
        } = *options;
        let vol = Volume::new(&geometry)?;
        if !(gamma.is_finite() && gamma > 1.0) {
            return Err(param("gamma", format!("{gamma} must be > 1")));
        }
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(t_bdc) || !pos(gas_constant) {
            return Err(param(
                "t_bdc/gas_constant",
                format!("{t_bdc} K, {gas_constant} J/(kg K) must be > 0"),
            ));
        }
        if !pos(resolution) || resolution > 1f64.to_radians() {
            return Err(param("resolution", format!("{resolution} rad must be in (0, 1°]")));
        }
        let trace = |detail: String| CylinderError::Trace {
            path: path.to_path_buf(),
            detail,
        };
        if deg.len() < 4 {
            return Err(trace(format!("{} samples: need at least 4 covering 720°", deg.len())));
        }
        let first = deg[0];
        // Keep samples within one cycle [first, first + 720).
        let n_in = deg.iter().take_while(|&&a| a < first + 720.0 - 1e-9).count();
        let (deg, bar) = (&deg[..n_in], &bar[..n_in]);
        let last = deg[n_in - 1];
        let max_step = deg.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let closing = first + 720.0 - last;
        // The step back to the first sample must be no longer than the longest step inside the trace (+1 %).
        if n_in < 4 || closing > 1.01 * max_step + 1e-9 {
            return Err(trace(format!(
                "angles {first}..{last} deg do not cover a 720° cycle (gap of {closing:.3} deg to close it, \
                 longest step {max_step:.3} deg); give one full cycle, e.g. -360..359.5 or 0..719.5"
            )));
        }
        let half = (2.0 * PI / resolution).ceil() as usize;
        let step = 2.0 * PI / half as f64;
        let n = 2 * half;
        let mut table = Table {
            p: vec![0.0; n],
            t: vec![0.0; n],
            step,
        };
        // Periodic linear resampling onto [−180°, 540°).
        let mut j = 0usize; // segment index: between sample j and j+1 (j = n_in-1 wraps to the first + 720)
        let node = |k: usize| -> (f64, f64) {
            if k < n_in {
                (deg[k], bar[k])
            } else {
                (deg[0] + 720.0, bar[0])
            }
        };
        let mut samples: Vec<(f64, usize)> = (0..n)
            .map(|i| {
                let a = (-PI + i as f64 * step).to_degrees();
                ((a - first).rem_euclid(720.0) + first, i)
            })
            .collect();
        samples.sort_by(|x, y| x.0.total_cmp(&y.0));
        for (a, i) in samples {
            while j + 1 < n_in && node(j + 1).0 <= a {
                j += 1;
            }
            let (a0, p0) = node(j);
            let (a1, p1) = node(j + 1);
            let f = ((a - a0) / (a1 - a0)).clamp(0.0, 1.0);
            table.p[i] = (p0 + f * (p1 - p0)) * 1e5;
        }
        // Temperatures: trapped mass from the pressure at the BDC before firing (table node 0).
        let mass = table.p[0] * vol.v(-PI) / (gas_constant * t_bdc);
        for i in 0..n {
            let phi = -PI + i as f64 * step;
            table.t[i] = if phi <= PI {
                table.p[i] * vol.v(phi) / (mass * gas_constant)
            } else if phi < 2.0 * PI {
                let i_evo = n / 2;
                let t_evo = table.p[i_evo] * vol.v(PI) / (mass * gas_constant);
                // Exhaust stroke: isentropic expansion from the state at BDC.
                t_evo * (table.p[i] / table.p[i_evo]).powf((gamma - 1.0) / gamma)
            } else {
                t_bdc
            };
        }
        Ok(MeasuredTrace { table })
    }

    /// Peak pressure (Pa) and its crank angle (rad ATDC) on the resampled grid.
    pub fn peak(&self) -> (f64, f64) {
        peak_of(&self.table)
    }
}

impl CylinderPressure for MeasuredTrace {
    fn pressure(&self, phi: f64) -> f64 {
        self.table.interp(&self.table.p, phi)
    }
    fn temperature(&self, phi: f64) -> f64 {
        self.table.interp(&self.table.t, phi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motored_is_polytropic() {
        let w = Wiebe::new(WiebeParams {
            load: 0.0,
            ..Default::default()
        })
        .unwrap();
        let g = w.params().geometry;
        let vol = Volume::new(&g).unwrap();
        let mut worst: f64 = 0.0;
        for deg in [-180.0f64, -120.0, -60.0, -10.0, 0.0, 5.0, 40.0, 90.0, 170.0] {
            let phi = deg.to_radians();
            // Closed form p V^γ = const.
            let exact = 3.2e5 * (vol.v(-PI) / vol.v(phi)).powf(1.33);
            worst = worst.max((w.pressure(phi) - exact).abs() / exact);
        }
        // RK4 at 0.025° sub-steps on a smooth polytrope: truncation ~1e-10; the table nodes are exact at
        // these angles (multiples of 0.1°), so 1e-8 is ample and a sign error in either term fails by O(1).
        assert!(worst < 1e-8, "{worst}");
        assert!((w.pressure(0.0) / 3.2e5 - 17.5f64.powf(1.33)).abs() < 1e-6 * 17.5f64.powf(1.33));
    }

    #[test]
    fn instantaneous_heat_release_at_tdc() {
        // Burn 8 kJ within 0.02° centred at TDC: constant-volume jump Δp = (γ−1) Q / V_c, then polytrope.
        let q = 8000.0;
        let d = 0.02f64.to_radians();
        let w = Wiebe::new(WiebeParams {
            start: -d / 2.0,
            duration: d,
            wiebe_a: 50.0, // burns 1 − e^−50 of the heat: all of it
            heat_full_load: q,
            ..Default::default()
        })
        .unwrap();
        let vol = Volume::new(&w.params().geometry).unwrap();
        let g = 1.33;
        let p_tdc = 3.2e5 * (vol.v(-PI) / vol.v(0.0)).powf(g);
        let p_after = p_tdc + (g - 1.0) * q / vol.v(0.0);
        for deg in [10.0f64, 30.0, 90.0] {
            let phi = deg.to_radians();
            let exact = p_after * (vol.v(0.0) / vol.v(phi)).powf(g);
            let rel = (w.pressure(phi) - exact).abs() / exact;
            // The volume changes by ~(0.01°)² relative terms during the 0.02° burn: < 1e-6.
            assert!(rel < 1e-5, "{deg}: {} vs {exact} ({rel})", w.pressure(phi));
        }
    }

    #[test]
    fn default_full_load_peak_and_temperature() {
        let w = Wiebe::new(WiebeParams::default()).unwrap();
        let (p, at) = w.peak();
        // physics.md: "peaks near 200 bar at ~10 deg ATDC" (plausibility band, not a target).
        assert!(p > 160e5 && p < 240e5, "peak {} bar", p / 1e5);
        assert!(
            at.to_degrees() > 3.0 && at.to_degrees() < 20.0,
            "at {}",
            at.to_degrees()
        );
        // Ideal gas: T at BDC equals the given T_bdc; T at the peak is p V / (m R).
        assert!((w.temperature(-PI) - 340.0).abs() < 1e-9);
        let t_peak = p * w.volume(at) / (w.trapped_mass() * 287.0);
        assert!((w.temperature(at) - t_peak).abs() < 1e-6 * t_peak);
        // Gas exchange at p_bdc.
        assert_eq!(w.pressure(3.0 * PI / 2.0), 3.2e5);
        // Periodic.
        assert!((w.pressure(0.3) - w.pressure(0.3 + 4.0 * PI)).abs() < 1e-6);
    }
}
