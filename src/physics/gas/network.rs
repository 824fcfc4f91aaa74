//! A network of ideal-gas chambers joined by isentropic orifices, integrated implicitly.
//!
//! State: the gas mass m_i of every volume chamber; p_i = m_i R T_i / V_i (thesis 2.21) with T_i and V_i
//! given per step (isothermal chambers). Boundary chambers (cylinder, crankcase) have a prescribed p and T.
//! A step of length dt solves implicit Euler, m_i^{n+1} = m_i^n + dt Σ_k s_ik ṁ_k(p^{n+1}), by Newton on
//! the volume-chamber pressures with a dense LU (partial pivoting) and a backtracking line search. Masses
//! are then updated with the converged flows, so the total mass changes exactly by dt × (boundary flows)
//! whatever the Newton tolerance: with closed ends it is conserved to round-off. Implicit Euler is
//! unconditionally stable for this stiff system (tiny groove volumes, large orifices) and first order in dt.
//!
//! An orifice is two-way (the signed flow of thesis 2.20) or one-way ([`OrificeKind::OneWay`]: a check valve
//! that passes the isentropic flow from a to b and nothing back). The one-way flow max(ṁ, 0) is continuous
//! (ṁ = 0 at Δp = 0) and piecewise smooth; its Jacobian entries are the exact derivatives of the branch in
//! force (zero while the valve is shut), a generalised Jacobian with which Newton converges as on the
//! two-way network.
use super::orifice::IsentropicOrifice;
use super::{GasError, GasProperties};

/// Index of a chamber in a [`GasNetwork`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChamberId(pub usize);

/// Index of an orifice in a [`GasNetwork`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct OrificeId(pub usize);

#[derive(Debug, Clone)]
struct Chamber {
    name: String,
    boundary: bool,
    volume: f64,
    temperature: f64,
    /// 1/sqrt(temperature), cached for the orifice flow.
    rs_t: f64,
    mass: f64,
    pressure: f64,
    /// Pressure at the start of the previous step (for the Newton predictor).
    p_prev: f64,
    /// Index among the unknowns (volume chambers), usize::MAX for boundaries.
    unknown: usize,
}

/// How an orifice conducts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrificeKind {
    /// Both ways: the signed isentropic flow (thesis 2.20), positive from a to b.
    #[default]
    TwoWay,
    /// From a to b only (a check valve): the isentropic flow while p_a > p_b, none while p_a <= p_b.
    OneWay,
}

#[derive(Debug, Clone)]
struct Orifice {
    name: String,
    kind: OrificeKind,
    a: usize,
    b: usize,
    cd: f64,
    area: f64,
    flow: f64,
}

impl Orifice {
    /// Mass flow a → b, kg/s, and its derivatives d/dp_a, d/dp_b, kg/(s Pa), at pressures `p_a`, `p_b` (Pa)
    /// and 1/sqrt(T) `rs_a`, `rs_b`: the one place an orifice's kind enters the network.
    #[inline]
    fn flow_derivs(&self, model: &IsentropicOrifice, p_a: f64, rs_a: f64, p_b: f64, rs_b: f64) -> (f64, f64, f64) {
        let f = model.flow_derivs_rs(self.cd * self.area, p_a, rs_a, p_b, rs_b);
        match self.kind {
            OrificeKind::TwoWay => f,
            // the valve shuts against reverse flow: flow and derivatives are those of the zero branch
            OrificeKind::OneWay if f.0 < 0.0 => (0.0, 0.0, 0.0),
            OrificeKind::OneWay => f,
        }
    }
}

/// Chambers and orifices with per-step areas, temperatures, volumes and boundary pressures.
///
/// Build with [`GasNetwork::add_chamber`], [`GasNetwork::add_boundary`], [`GasNetwork::add_orifice`];
/// per step set what changes (`set_area`, `set_boundary`, `set_temperature`, `set_volume`) and call
/// [`GasNetwork::step`]. No allocation per step.
#[derive(Debug, Clone)]
pub struct GasNetwork {
    gas: GasProperties,
    model: IsentropicOrifice,
    chambers: Vec<Chamber>,
    orifices: Vec<Orifice>,
    n_unknown: usize,
    // Newton scratch (n_unknown sized, reallocated only when the topology changes).
    jac: Vec<f64>,
    res: Vec<f64>,
    dp: Vec<f64>,
    p_new: Vec<f64>,
    p_try: Vec<f64>,
    flows: Vec<f64>,
    /// Relative Newton tolerance on the pressure residual (fraction of the largest pressure).
    tolerance: f64,
    max_iterations: usize,
    last_iterations: usize,
    /// Length of the last successful step, s (0 before the first).
    last_dt: f64,
}

fn check_pos(field: impl FnOnce() -> String, v: f64) -> Result<(), GasError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GasError::Parameter {
            field: field(),
            detail: format!("{v} must be finite and > 0"),
        })
    }
}

impl GasNetwork {
    /// An empty network for one gas.
    ///
    /// # Errors
    /// [`GasError::Parameter`] if κ <= 1 or R <= 0.
    pub fn new(gas: GasProperties) -> Result<Self, GasError> {
        if !(gas.kappa.is_finite() && gas.kappa > 1.0) {
            return Err(GasError::Parameter {
                field: "kappa".into(),
                detail: format!("{} must be > 1", gas.kappa),
            });
        }
        check_pos(|| "gas_constant".into(), gas.gas_constant)?;
        Ok(GasNetwork {
            gas,
            model: IsentropicOrifice::new(&gas),
            chambers: Vec::new(),
            orifices: Vec::new(),
            n_unknown: 0,
            jac: Vec::new(),
            res: Vec::new(),
            dp: Vec::new(),
            p_new: Vec::new(),
            p_try: Vec::new(),
            flows: Vec::new(),
            tolerance: 1e-10,
            max_iterations: 60,
            last_iterations: 0,
            last_dt: 0.0,
        })
    }

    /// Add a volume chamber (ideal gas, isothermal within a step) of `volume` m³, initial pressure `p` Pa abs
    /// and temperature `t` K.
    ///
    /// # Errors
    /// [`GasError::Parameter`] naming the chamber for a non-positive value.
    pub fn add_chamber(&mut self, name: &str, volume: f64, p: f64, t: f64) -> Result<ChamberId, GasError> {
        check_pos(|| format!("chamber {name} volume"), volume)?;
        check_pos(|| format!("chamber {name} pressure"), p)?;
        check_pos(|| format!("chamber {name} temperature"), t)?;
        let mass = p * volume / (self.gas.gas_constant * t);
        self.chambers.push(Chamber {
            name: name.to_string(),
            boundary: false,
            volume,
            temperature: t,
            rs_t: 1.0 / t.sqrt(),
            mass,
            pressure: p,
            p_prev: p,
            unknown: self.n_unknown,
        });
        self.n_unknown += 1;
        self.resize();
        Ok(ChamberId(self.chambers.len() - 1))
    }

    /// Add a boundary chamber with prescribed pressure `p` Pa abs and temperature `t` K (set per step with
    /// [`GasNetwork::set_boundary`]).
    ///
    /// # Errors
    /// [`GasError::Parameter`] naming the chamber for a non-positive value.
    pub fn add_boundary(&mut self, name: &str, p: f64, t: f64) -> Result<ChamberId, GasError> {
        check_pos(|| format!("chamber {name} pressure"), p)?;
        check_pos(|| format!("chamber {name} temperature"), t)?;
        self.chambers.push(Chamber {
            name: name.to_string(),
            boundary: true,
            volume: f64::INFINITY,
            temperature: t,
            rs_t: 1.0 / t.sqrt(),
            mass: f64::INFINITY,
            pressure: p,
            p_prev: p,
            unknown: usize::MAX,
        });
        Ok(ChamberId(self.chambers.len() - 1))
    }

    /// Add an orifice between chambers `a` and `b` with discharge coefficient `cd` (thesis 2.20's ψ) and
    /// initial area `area` m² (>= 0). Flows are signed positive from a to b.
    ///
    /// # Errors
    /// [`GasError::Parameter`] for an unknown chamber, a = b, or cd/area out of range.
    pub fn add_orifice(
        &mut self,
        name: &str,
        a: ChamberId,
        b: ChamberId,
        cd: f64,
        area: f64,
    ) -> Result<OrificeId, GasError> {
        self.add_orifice_of_kind(name, OrificeKind::TwoWay, a, b, cd, area)
    }

    /// Add a one-way orifice ([`OrificeKind::OneWay`]) that passes gas from `a` to `b` only, with
    /// discharge coefficient `cd` and initial area `area` m² (>= 0). Its flow is >= 0.
    ///
    /// # Errors
    /// As [`GasNetwork::add_orifice`].
    pub fn add_one_way_orifice(
        &mut self,
        name: &str,
        a: ChamberId,
        b: ChamberId,
        cd: f64,
        area: f64,
    ) -> Result<OrificeId, GasError> {
        self.add_orifice_of_kind(name, OrificeKind::OneWay, a, b, cd, area)
    }

    fn add_orifice_of_kind(
        &mut self,
        name: &str,
        kind: OrificeKind,
        a: ChamberId,
        b: ChamberId,
        cd: f64,
        area: f64,
    ) -> Result<OrificeId, GasError> {
        let n = self.chambers.len();
        if a.0 >= n || b.0 >= n || a == b {
            return Err(GasError::Parameter {
                field: format!("orifice {name}"),
                detail: format!(
                    "chambers {} and {} must be two different existing chambers (have {n})",
                    a.0, b.0
                ),
            });
        }
        check_pos(|| format!("orifice {name} cd"), cd)?;
        if !(area.is_finite() && area >= 0.0) {
            return Err(GasError::Parameter {
                field: format!("orifice {name} area"),
                detail: format!("{area} m² must be finite and >= 0"),
            });
        }
        self.orifices.push(Orifice {
            name: name.to_string(),
            kind,
            a: a.0,
            b: b.0,
            cd,
            area,
            flow: 0.0,
        });
        self.flows.push(0.0);
        Ok(OrificeId(self.orifices.len() - 1))
    }

    fn resize(&mut self) {
        let n = self.n_unknown;
        self.jac.resize(n * n, 0.0);
        self.res.resize(n, 0.0);
        self.dp.resize(n, 0.0);
        self.p_new.resize(n, 0.0);
        self.p_try.resize(n, 0.0);
    }

    /// Set an orifice's flow area for the next step, m² (>= 0; 0 closes it). Negative or non-finite areas
    /// are taken as 0 (a closed gap).
    pub fn set_area(&mut self, id: OrificeId, area: f64) {
        if let Some(o) = self.orifices.get_mut(id.0) {
            o.area = if area.is_finite() && area > 0.0 { area } else { 0.0 };
        }
    }

    /// Set a boundary chamber's pressure (Pa abs) and temperature (K) for the next step.
    ///
    /// # Errors
    /// [`GasError::Parameter`] if the chamber is not a boundary or a value is not positive.
    pub fn set_boundary(&mut self, id: ChamberId, p: f64, t: f64) -> Result<(), GasError> {
        let c = self.chamber_mut(id)?;
        if !c.boundary {
            return Err(GasError::Parameter {
                field: format!("chamber {}", c.name),
                detail: "is a volume chamber, not a boundary".into(),
            });
        }
        check_pos(|| format!("chamber {} pressure", c.name), p)?;
        check_pos(|| format!("chamber {} temperature", c.name), t)?;
        c.pressure = p;
        c.temperature = t;
        c.rs_t = 1.0 / t.sqrt();
        Ok(())
    }

    /// Set a chamber's gas temperature, K, for the next step (its mass is kept, so its pressure follows).
    ///
    /// # Errors
    /// [`GasError::Parameter`] for an unknown chamber or a non-positive temperature.
    pub fn set_temperature(&mut self, id: ChamberId, t: f64) -> Result<(), GasError> {
        let r = self.gas.gas_constant;
        let c = self.chamber_mut(id)?;
        check_pos(|| format!("chamber {} temperature", c.name), t)?;
        c.temperature = t;
        c.rs_t = 1.0 / t.sqrt();
        if !c.boundary {
            c.pressure = c.mass * r * t / c.volume;
        }
        Ok(())
    }

    /// Set a volume chamber's volume, m³, for the next step (mass kept).
    ///
    /// # Errors
    /// [`GasError::Parameter`] for an unknown or boundary chamber or a non-positive volume.
    pub fn set_volume(&mut self, id: ChamberId, v: f64) -> Result<(), GasError> {
        let r = self.gas.gas_constant;
        let c = self.volume_chamber_mut(id, "a boundary chamber has no volume")?;
        check_pos(|| format!("chamber {} volume", c.name), v)?;
        c.volume = v;
        c.pressure = c.mass * r * c.temperature / v;
        Ok(())
    }

    /// Set a volume chamber's pressure, Pa abs (its mass follows from its volume and temperature, thesis
    /// 2.21): a start state taken from another network.
    ///
    /// # Errors
    /// [`GasError::Parameter`] for an unknown or boundary chamber or a non-positive pressure.
    pub fn set_pressure(&mut self, id: ChamberId, p: f64) -> Result<(), GasError> {
        let r = self.gas.gas_constant;
        let c = self.volume_chamber_mut(id, "a boundary chamber's pressure is set with set_boundary")?;
        check_pos(|| format!("chamber {} pressure", c.name), p)?;
        c.pressure = p;
        c.mass = p * c.volume / (r * c.temperature);
        Ok(())
    }

    /// A volume chamber, or the error `boundary` for a boundary one.
    fn volume_chamber_mut(&mut self, id: ChamberId, boundary: &str) -> Result<&mut Chamber, GasError> {
        let c = self.chamber_mut(id)?;
        if c.boundary {
            return Err(GasError::Parameter {
                field: format!("chamber {}", c.name),
                detail: boundary.into(),
            });
        }
        Ok(c)
    }

    fn chamber_mut(&mut self, id: ChamberId) -> Result<&mut Chamber, GasError> {
        let n = self.chambers.len();
        self.chambers.get_mut(id.0).ok_or_else(|| GasError::Parameter {
            field: format!("chamber {}", id.0),
            detail: format!("no such chamber (network has {n})"),
        })
    }

    /// Pressure of a chamber, Pa abs (end of the last step; NaN for an unknown id).
    pub fn pressure(&self, id: ChamberId) -> f64 {
        self.chambers.get(id.0).map_or(f64::NAN, |c| c.pressure)
    }

    /// Gas mass of a volume chamber, kg (infinite for a boundary; NaN for an unknown id).
    pub fn mass(&self, id: ChamberId) -> f64 {
        self.chambers.get(id.0).map_or(f64::NAN, |c| c.mass)
    }

    /// Volume of a chamber, m³ (infinite for a boundary; NaN for an unknown id).
    pub fn volume(&self, id: ChamberId) -> f64 {
        self.chambers.get(id.0).map_or(f64::NAN, |c| c.volume)
    }

    /// Flow area of an orifice for the next (or last) step, m² (NaN for an unknown id).
    pub fn area(&self, id: OrificeId) -> f64 {
        self.orifices.get(id.0).map_or(f64::NAN, |o| o.area)
    }

    /// How an orifice conducts (`None` for an unknown id).
    pub fn orifice_kind(&self, id: OrificeId) -> Option<OrificeKind> {
        self.orifices.get(id.0).map(|o| o.kind)
    }

    /// Discharge coefficient ψ of an orifice (thesis 2.20; NaN for an unknown id).
    pub fn discharge_coefficient(&self, id: OrificeId) -> f64 {
        self.orifices.get(id.0).map_or(f64::NAN, |o| o.cd)
    }

    /// The orifice of this name, if any.
    pub fn orifice_by_name(&self, name: &str) -> Option<OrificeId> {
        self.orifices.iter().position(|o| o.name == name).map(OrificeId)
    }

    /// The chamber of this name, if any.
    pub fn chamber_by_name(&self, name: &str) -> Option<ChamberId> {
        self.chambers.iter().position(|c| c.name == name).map(ChamberId)
    }

    /// Temperature of a chamber, K.
    pub fn temperature(&self, id: ChamberId) -> f64 {
        self.chambers.get(id.0).map_or(f64::NAN, |c| c.temperature)
    }

    /// Chamber name as given to `add_*`.
    pub fn chamber_name(&self, id: ChamberId) -> &str {
        self.chambers.get(id.0).map_or("", |c| c.name.as_str())
    }

    /// Orifice name as given to `add_orifice`.
    pub fn orifice_name(&self, id: OrificeId) -> &str {
        self.orifices.get(id.0).map_or("", |o| o.name.as_str())
    }

    /// Mass flow through an orifice during the last step, kg/s, positive from its chamber a to b
    /// (the implicit end-of-step flow: the mass moved in the step is dt × flow).
    pub fn flow(&self, id: OrificeId) -> f64 {
        self.orifices.get(id.0).map_or(f64::NAN, |o| o.flow)
    }

    /// Total gas mass in the volume chambers, kg.
    pub fn total_mass(&self) -> f64 {
        self.chambers.iter().filter(|c| !c.boundary).map(|c| c.mass).sum()
    }

    /// Number of chambers (volume and boundary).
    pub fn n_chambers(&self) -> usize {
        self.chambers.len()
    }

    /// Number of orifices.
    pub fn n_orifices(&self) -> usize {
        self.orifices.len()
    }

    /// Newton iterations of the last step.
    pub fn last_iterations(&self) -> usize {
        self.last_iterations
    }

    /// The gas properties.
    pub fn gas(&self) -> &GasProperties {
        &self.gas
    }

    /// Set the relative Newton tolerance (residual in Pa as a fraction of the largest chamber pressure;
    /// default 1e-10). Mass conservation does not depend on it (module doc).
    pub fn set_tolerance(&mut self, tol: f64) {
        if tol.is_finite() && tol > 0.0 {
            self.tolerance = tol;
        }
    }

    /// Set the Newton iteration limit (default 60; at least 1).
    pub fn set_max_iterations(&mut self, n: usize) {
        self.max_iterations = n.max(1);
    }

    /// Pressure of chamber `i` under the trial pressures `p` of the unknowns.
    #[inline]
    fn p_of(&self, i: usize, p: &[f64]) -> f64 {
        let c = &self.chambers[i];
        if c.boundary {
            c.pressure
        } else {
            p[c.unknown]
        }
    }

    /// Scaled implicit-Euler residual F_i = p_i − (m_i^n + dt Σ s_ik ṁ_k) R T_i / V_i (Pa) into `res`,
    /// flows into `flows`, and (if `jac`) the Jacobian. Returns max |F_i|.
    fn residual(&mut self, p: &[f64], dt: f64, with_jac: bool, res: &mut [f64], jac: &mut [f64]) -> f64 {
        let n = self.n_unknown;
        let r = self.gas.gas_constant;
        for c in self.chambers.iter().filter(|c| !c.boundary) {
            res[c.unknown] = 0.0;
        }
        if with_jac {
            jac.iter_mut().for_each(|x| *x = 0.0);
        }
        // res temporarily accumulates the net inflow Σ s_ik ṁ_k (kg/s); jac accumulates −∂(net inflow)/∂p.
        for (k, o) in self.orifices.iter().enumerate() {
            let (pa, pb) = (self.p_of(o.a, p), self.p_of(o.b, p));
            let (ra, rb) = (self.chambers[o.a].rs_t, self.chambers[o.b].rs_t);
            let (m, da, db) = o.flow_derivs(&self.model, pa, ra, pb, rb);
            self.flows[k] = m;
            let ua = self.chambers[o.a].unknown;
            let ub = self.chambers[o.b].unknown;
            if ua != usize::MAX {
                res[ua] -= m;
                if with_jac {
                    jac[ua * n + ua] += da;
                    if ub != usize::MAX {
                        jac[ua * n + ub] += db;
                    }
                }
            }
            if ub != usize::MAX {
                res[ub] += m;
                if with_jac {
                    jac[ub * n + ub] -= db;
                    if ua != usize::MAX {
                        jac[ub * n + ua] -= da;
                    }
                }
            }
        }
        let mut worst: f64 = 0.0;
        for c in self.chambers.iter().filter(|c| !c.boundary) {
            let i = c.unknown;
            let scale = r * c.temperature / c.volume; // Pa per kg
            res[i] = p[i] - (c.mass + dt * res[i]) * scale;
            worst = worst.max(res[i].abs());
            if with_jac {
                for j in 0..n {
                    jac[i * n + j] *= dt * scale;
                }
                jac[i * n + i] += 1.0;
            }
        }
        worst
    }

    /// Advance the network by `dt` seconds (implicit Euler, module doc).
    ///
    /// # Errors
    /// [`GasError::Parameter`] for dt <= 0; [`GasError::NoConvergence`] if Newton fails (the state is then
    /// left unchanged).
    pub fn step(&mut self, dt: f64) -> Result<(), GasError> {
        check_pos(|| "time step dt".into(), dt)?;
        let n = self.n_unknown;
        if n == 0 {
            // Only boundaries: flows are explicit functions of the prescribed pressures.
            for (k, o) in self.orifices.iter_mut().enumerate() {
                let (ca, cb) = (&self.chambers[o.a], &self.chambers[o.b]);
                o.flow = o.flow_derivs(&self.model, ca.pressure, ca.rs_t, cb.pressure, cb.rs_t).0;
                self.flows[k] = o.flow;
            }
            self.last_iterations = 0;
            return Ok(());
        }
        let mut p = std::mem::take(&mut self.p_new);
        let mut p_try = std::mem::take(&mut self.p_try);
        let mut res = std::mem::take(&mut self.res);
        let mut jac = std::mem::take(&mut self.jac);
        let mut dp = std::mem::take(&mut self.dp);
        let mut p_scale: f64 = 0.0;
        for c in &self.chambers {
            if !c.boundary {
                // Predictor: linear extrapolation of the last step's rate (Newton's start only).
                let ratio = if self.last_dt > 0.0 {
                    (dt / self.last_dt).min(4.0)
                } else {
                    0.0
                };
                let guess = c.pressure + ratio * (c.pressure - c.p_prev);
                p[c.unknown] = if guess > 0.5 * c.pressure { guess } else { c.pressure };
            }
            p_scale = p_scale.max(c.pressure);
        }
        let tol = self.tolerance * p_scale;
        let mut norm = self.residual(&p, dt, true, &mut res, &mut jac);
        let mut it = 0;
        let mut ok = norm <= tol;
        while !ok && it < self.max_iterations {
            it += 1;
            for i in 0..n {
                dp[i] = -res[i];
            }
            if !lu_solve(&mut jac, &mut dp, n) {
                break;
            }
            // Backtracking line search on max |F|, keeping pressures positive.
            let mut lambda = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                for i in 0..n {
                    p_try[i] = (p[i] + lambda * dp[i]).max(0.05 * p[i]);
                }
                let trial = self.residual(&p_try, dt, true, &mut res, &mut jac);
                if trial <= (1.0 - 1e-4 * lambda) * norm || trial <= tol {
                    accepted = true;
                    norm = trial;
                    break;
                }
                lambda *= 0.5;
            }
            if !accepted {
                break;
            }
            // res, jac and flows are those of the accepted point.
            std::mem::swap(&mut p, &mut p_try);
            ok = norm <= tol;
        }
        let result = if ok {
            // self.flows holds the flows at the converged p (the last residual evaluation was at p).
            let r = self.gas.gas_constant;
            for (k, o) in self.orifices.iter_mut().enumerate() {
                o.flow = self.flows[k];
            }
            for o in &self.orifices {
                if !self.chambers[o.a].boundary {
                    self.chambers[o.a].mass -= dt * o.flow;
                }
                if !self.chambers[o.b].boundary {
                    self.chambers[o.b].mass += dt * o.flow;
                }
            }
            for c in self.chambers.iter_mut().filter(|c| !c.boundary) {
                c.p_prev = c.pressure;
                c.pressure = c.mass * r * c.temperature / c.volume;
            }
            self.last_iterations = it;
            self.last_dt = dt;
            Ok(())
        } else {
            Err(GasError::NoConvergence {
                iterations: it,
                residual: norm,
                dt,
            })
        };
        self.p_new = p;
        self.p_try = p_try;
        self.res = res;
        self.jac = jac;
        self.dp = dp;
        result
    }
}

/// Solve A x = b in place (A row-major n×n, destroyed; b becomes x) by Gaussian elimination with partial
/// pivoting. Returns false for a singular matrix.
fn lu_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for k in 0..n {
        let mut piv = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                piv = i;
            }
        }
        if !(best > 0.0) || !best.is_finite() {
            return false;
        }
        if piv != k {
            for j in 0..n {
                a.swap(k * n + j, piv * n + j);
            }
            b.swap(k, piv);
        }
        let d = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / d;
            if f != 0.0 {
                for j in k..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k * n + j] * b[j];
        }
        b[k] = s / a[k * n + k];
    }
    true
}
