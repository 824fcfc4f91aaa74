//! Isentropic orifice mass flow with a discharge coefficient (thesis 2.20), signed and regularised at Δp → 0.
//!
//! ṁ = C_d A p_u sqrt(2 / (R T_u)) ψ(r), r = p_d / p_u, ψ(r) = sqrt(κ/(κ−1) (r^(2/κ) − r^((κ+1)/κ))) for
//! r > r* = (2/(κ+1))^(κ/(κ−1)) and ψ(r*) (choked) below. Thesis 2.20 writes the pressure ratio as p0/pc
//! with pc outside the root; the formula is the standard one with pc the upstream and p0 the downstream
//! pressure (ψ ≤ 0 otherwise), which is what is implemented. Upstream = the higher pressure; the sign gives the
//! direction, so reverse flow (blow-back) needs no second orifice.
//!
//! Regularisation: ψ ≈ sqrt(1 − r) as r → 1, so dṁ/dΔp is infinite at Δp = 0 and Newton fails there.
//! For ε = 1 − r < [`REG_BAND`] we use ψ = ψ(1 − ε_b) (5 s − s³)/4 with s = ε/ε_b: value and slope match
//! sqrt(ε) at the band edge (to O(ε_b)), odd in Δp, finite slope at 0. The flow inside the band is at most
//! C_d A sqrt(2 ρ_u p_u ε_b) (Bernoulli at Δp = ε_b p_u), i.e. 10 % of the flow at a 1 % pressure difference
//! (ṁ ∝ sqrt Δp there); at 186 bar the band is Δp < 1.9 kPa, at 1 bar 10 Pa.
use super::GasProperties;

/// Relative pressure difference ε_b = Δp / p_u below which the flow function is regularised (see module doc).
pub const REG_BAND: f64 = 1e-4;

/// Precomputed constants of the isentropic orifice for one gas.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsentropicOrifice {
    kappa: f64,
    inv_kappa: f64,
    k_fac: f64,
    r_crit: f64,
    psi_crit: f64,
    sqrt2_over_r: f64,
    psi_band: f64,
    dpsi_band_scale: f64,
}

impl IsentropicOrifice {
    /// Constants for a gas (κ > 1 and R > 0 are the caller's responsibility; see [`GasProperties`]).
    pub fn new(gas: &GasProperties) -> Self {
        let k = gas.kappa;
        let r_crit = (2.0 / (k + 1.0)).powf(k / (k - 1.0));
        let k_fac = k / (k - 1.0);
        let psi = |r: f64| {
            let x = r.powf(1.0 / k);
            (k_fac * (x * x - r * x)).max(0.0).sqrt()
        };
        let psi_band = psi(1.0 - REG_BAND);
        IsentropicOrifice {
            kappa: k,
            inv_kappa: 1.0 / k,
            k_fac,
            r_crit,
            psi_crit: psi(r_crit),
            sqrt2_over_r: (2.0 / gas.gas_constant).sqrt(),
            psi_band,
            dpsi_band_scale: psi_band / REG_BAND,
        }
    }

    /// Critical pressure ratio r* = (2/(κ+1))^(κ/(κ−1)) below which the flow is choked.
    pub fn critical_ratio(&self) -> f64 {
        self.r_crit
    }

    /// Isentropic exponent κ.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// ψ(r) and dψ/dr for 0 < r <= 1 (regularised band included).
    #[inline]
    fn psi(&self, r: f64) -> (f64, f64) {
        if r <= self.r_crit {
            return (self.psi_crit, 0.0);
        }
        let eps = 1.0 - r;
        if eps < REG_BAND {
            let s = eps / REG_BAND;
            // d/dr = −d/dε
            return (
                self.psi_band * (5.0 * s - s * s * s) * 0.25,
                -self.dpsi_band_scale * (5.0 - 3.0 * s * s) * 0.25,
            );
        }
        let x = r.powf(self.inv_kappa);
        let psi = (self.k_fac * (x * x - r * x)).sqrt();
        let dpsi = self.k_fac * (2.0 * self.inv_kappa * x * x / r - (1.0 + self.inv_kappa) * x) / (2.0 * psi);
        (psi, dpsi)
    }

    /// Signed mass flow from side a to side b, kg/s, and its derivatives d/dp_a, d/dp_b (kg/(s Pa)).
    /// `cd_area` = C_d A, m²; pressures Pa abs (> 0); temperatures K (upstream one used).
    #[inline]
    pub fn flow_derivs(&self, cd_area: f64, p_a: f64, t_a: f64, p_b: f64, t_b: f64) -> (f64, f64, f64) {
        self.flow_derivs_rs(cd_area, p_a, 1.0 / t_a.sqrt(), p_b, 1.0 / t_b.sqrt())
    }

    /// [`IsentropicOrifice::flow_derivs`] with the temperatures given as 1/sqrt(T) (precomputed per step).
    #[inline]
    pub(crate) fn flow_derivs_rs(&self, cd_area: f64, p_a: f64, rs_a: f64, p_b: f64, rs_b: f64) -> (f64, f64, f64) {
        if cd_area <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let (sign, pu, rs, pd) = if p_a >= p_b {
            (1.0, p_a, rs_a, p_b)
        } else {
            (-1.0, p_b, rs_b, p_a)
        };
        let c = cd_area * self.sqrt2_over_r * rs;
        let r = pd / pu;
        let (psi, dpsi) = self.psi(r);
        let m = c * pu * psi;
        // ∂/∂p_u (p_u ψ(p_d/p_u)) = ψ − r ψ', ∂/∂p_d = ψ'.
        let d_up = c * (psi - r * dpsi);
        let d_down = c * dpsi;
        if sign > 0.0 {
            (m, d_up, d_down)
        } else {
            // ṁ_ab = −ṁ(up = b): ∂/∂p_a = −d_down, ∂/∂p_b = −d_up.
            (-m, -d_down, -d_up)
        }
    }

    /// Signed mass flow from a to b, kg/s (see [`IsentropicOrifice::flow_derivs`]).
    #[inline]
    pub fn flow(&self, cd_area: f64, p_a: f64, t_a: f64, p_b: f64, t_b: f64) -> f64 {
        self.flow_derivs(cd_area, p_a, t_a, p_b, t_b).0
    }
}

/// Signed isentropic orifice mass flow from chamber a to chamber b, kg/s (thesis 2.20; module doc).
/// `area` m², `cd` discharge coefficient (ψ of the thesis), pressures Pa abs, temperatures K.
pub fn orifice_flow(area: f64, cd: f64, p_a: f64, t_a: f64, p_b: f64, t_b: f64, gas: &GasProperties) -> f64 {
    IsentropicOrifice::new(gas).flow(cd * area, p_a, t_a, p_b, t_b)
}

/// [`orifice_flow`] and its partial derivatives with respect to p_a and p_b, kg/(s Pa).
pub fn orifice_flow_derivs(
    area: f64,
    cd: f64,
    p_a: f64,
    t_a: f64,
    p_b: f64,
    t_b: f64,
    gas: &GasProperties,
) -> (f64, f64, f64) {
    IsentropicOrifice::new(gas).flow_derivs(cd * area, p_a, t_a, p_b, t_b)
}
