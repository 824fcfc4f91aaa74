//! Archard wear of the ring faces and of the liner along the stroke (thesis 2.18–2.19).
//!
//! Thesis 2.18: wear load W_L = (1/t_cycl) ∫ p_a μ |U| dt (W/m², the asperity friction power per area);
//! thesis 2.19: wear depth h_v = (k / H) W_L t_acc, with k the (dimensionless) wear coefficient, H the
//! hardness of the softer surface (Pa) and t_acc the running time the wear stands for. The thesis' form
//! carries the friction coefficient μ (a friction-energy Archard law): its k is the classical Archard
//! coefficient divided by μ. Depth rate per point: dh/dt = (k/H) p_a μ |U|.
//!
//! Both bodies accumulate the same Archard integral I = ∫ p_a μ |U| dt (J/m²) at the points in contact,
//! the ring at its face cells, the liner at the liner positions those cells pass over. Over the simulated
//! time t_sim the depth after a running time t_acc is h = (k/H) (I / t_sim) t_acc; the time-acceleration
//! factor (real cycles per simulated cycle) is t_acc / t_sim ([`acceleration_factor`]).
//!
//! Liner coordinate: s, metres along the cylinder axis, **positive downward**, from a reference the caller
//! chooses (e.g. the top ring's top edge at TDC); a face cell at face coordinate x (from the ring's top
//! edge) is at s = s_top + x. Worn depth is material removed: it **adds** to the gap (h = h_nominal +
//! wear).

/// Invalid wear-law or grid input.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum WearError {
    /// A constant or grid value is out of range.
    #[error("wear: {what} = {value} is invalid: {fix}")]
    Invalid {
        /// Name.
        what: &'static str,
        /// Value given.
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
}

fn check(what: &'static str, value: f64, ok: bool, fix: &'static str) -> Result<(), WearError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(WearError::Invalid { what, value, fix })
    }
}

/// Archard constants of one body (thesis 2.19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArchardLaw {
    /// Wear coefficient k (dimensionless, thesis 2.19 form: includes 1/μ of the classical coefficient).
    pub k: f64,
    /// Hardness H of the worn body, Pa.
    pub hardness: f64,
}

impl ArchardLaw {
    /// Check k >= 0 and H > 0.
    ///
    /// # Errors
    /// [`WearError::Invalid`] naming the constant.
    pub fn new(k: f64, hardness: f64) -> Result<Self, WearError> {
        check("k", k, k >= 0.0, "wear coefficient must be >= 0")?;
        check("hardness", hardness, hardness > 0.0, "hardness must be > 0 Pa")?;
        Ok(ArchardLaw { k, hardness })
    }

    /// Depth, m, for an Archard integral `integral` (J/m²) gathered over `t_sim` s, extrapolated to a running
    /// time `t_acc` s: (k/H) (integral / t_sim) t_acc (thesis 2.19 with 2.18's mean over t_sim).
    pub fn depth(&self, integral: f64, t_sim: f64, t_acc: f64) -> f64 {
        if t_sim > 0.0 {
            self.k / self.hardness * integral / t_sim * t_acc
        } else {
            0.0
        }
    }
}

/// Time-acceleration factor t_acc / t_sim: how many times the simulated interval is repeated.
pub fn acceleration_factor(t_acc: f64, t_sim: f64) -> f64 {
    t_acc / t_sim
}

/// Wear of one ring's running face on the film solver's face cells (uniform, width dx from x = 0 at the
/// top edge).
#[derive(Debug, Clone, PartialEq)]
pub struct RingWear {
    law: ArchardLaw,
    dx: f64,
    integral: Vec<f64>,
    time: f64,
}

impl RingWear {
    /// `cells` face cells of width `dx` m.
    ///
    /// # Errors
    /// [`WearError::Invalid`] for zero cells or dx <= 0.
    pub fn new(law: ArchardLaw, cells: usize, dx: f64) -> Result<Self, WearError> {
        check("cells", cells as f64, cells > 0, "need at least one face cell")?;
        check("dx", dx, dx > 0.0, "face cell width must be > 0 m")?;
        Ok(RingWear {
            law,
            dx,
            integral: vec![0.0; cells],
            time: 0.0,
        })
    }

    /// Add one step: the ring slid `slide` m over the liner (|U| dt, sign ignored) with the asperity contact
    /// pressure `contact_pressure[i]` (Pa) on face cell i and asperity friction coefficient `mu`; the step's
    /// duration `dt` s adds to the simulated time. Cells beyond the shorter of the two lengths are skipped.
    pub fn deposit(&mut self, slide: f64, contact_pressure: &[f64], mu: f64, dt: f64) {
        let d = slide.abs() * mu;
        for (acc, &p) in self.integral.iter_mut().zip(contact_pressure) {
            // thesis 2.18 integrand p_a μ |U| dt
            *acc += p.max(0.0) * d;
        }
        self.time += dt;
    }

    /// Archard integral per face cell, J/m².
    pub fn integral(&self) -> &[f64] {
        &self.integral
    }

    /// Simulated time gathered, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Wear load per face cell, W/m² (thesis 2.18: the Archard integral over the simulated time; 0 before
    /// any time has passed).
    pub fn wear_load(&self) -> Vec<f64> {
        let t = self.time;
        self.integral
            .iter()
            .map(|&i| if t > 0.0 { i / t } else { 0.0 })
            .collect()
    }

    /// Forget what was gathered (e.g. to keep only the last, periodic cycle).
    pub fn reset(&mut self) {
        self.integral.iter_mut().for_each(|v| *v = 0.0);
        self.time = 0.0;
    }

    /// Wear depth per face cell after a running time `t_acc` s (thesis 2.19), m. Add it to the face profile
    /// (the worn face recedes: a larger gap) and re-zero the profile's minimum.
    pub fn depth(&self, t_acc: f64) -> Vec<f64> {
        self.integral
            .iter()
            .map(|&i| self.law.depth(i, self.time, t_acc))
            .collect()
    }

    /// The worn face profile per cell, m: `profile[i]` + wear depth after `t_acc` s, shifted so that its
    /// minimum is 0 (the film offset stays the minimum nominal gap). Cells beyond the shorter length are
    /// dropped.
    pub fn worn_profile(&self, profile: &[f64], t_acc: f64) -> Vec<f64> {
        let mut out: Vec<f64> = profile.iter().zip(self.depth(t_acc)).map(|(p, d)| p + d).collect();
        let lo = out.iter().cloned().fold(f64::INFINITY, f64::min);
        if lo.is_finite() {
            out.iter_mut().for_each(|v| *v -= lo);
        }
        out
    }

    /// Worn volume of the whole ring after `t_acc` s, m³: Σ depth dx × π D.
    pub fn volume(&self, t_acc: f64, bore: f64) -> f64 {
        let s: f64 = self.integral.iter().sum();
        self.law.depth(s, self.time, t_acc) * self.dx * std::f64::consts::PI * bore
    }
}

/// Liner wear on a grid of bins along the stroke.
#[derive(Debug, Clone, PartialEq)]
pub struct LinerWear {
    law: ArchardLaw,
    s0: f64,
    ds: f64,
    integral: Vec<f64>,
    lost: f64,
    time: f64,
}

/// ∫_{-∞}^{t} ramp = max(t, 0)² / 2.
fn q(t: f64) -> f64 {
    let t = t.max(0.0);
    0.5 * t * t
}

/// ∫_{s0}^{s1} (1_[a0,a1] * 1_[c0,c1])(s) ds: the trapezoid (convolution of two boxes) written with four
/// ramps, integrated in closed form.
fn box_box_bin(a0: f64, a1: f64, c0: f64, c1: f64, s0: f64, s1: f64) -> f64 {
    let f = |s: f64| q(s - a0 - c0) - q(s - a1 - c0) - q(s - a0 - c1) + q(s - a1 - c1);
    f(s1) - f(s0)
}

impl LinerWear {
    /// `bins` bins of width `ds` m starting at liner position `s0` m (downward).
    ///
    /// # Errors
    /// [`WearError::Invalid`] for zero bins, ds <= 0 or a non-finite s0.
    pub fn new(law: ArchardLaw, s0: f64, ds: f64, bins: usize) -> Result<Self, WearError> {
        check("s0", s0, true, "grid start must be finite (m)")?;
        check("ds", ds, ds > 0.0, "bin width must be > 0 m")?;
        check("bins", bins as f64, bins > 0, "need at least one liner bin")?;
        Ok(LinerWear {
            law,
            s0,
            ds,
            integral: vec![0.0; bins],
            lost: 0.0,
            time: 0.0,
        })
    }

    /// Add one ring's step: its top edge moved from liner position `s_top_start` to `s_top_end` (m), face
    /// cells of width `dx` (m) from the top edge carry the asperity pressure `contact_pressure[i]` (Pa, held
    /// over the step), friction coefficient `mu`. Each cell's pressure is spread over the liner it sweeps:
    /// at liner point s the deposit is μ p_i × (length of the ring travel during which cell i covers s),
    /// averaged exactly over each bin (overlap-weighted, so bins do not depend on where steps begin and
    /// end). What falls outside the grid is counted in [`Self::lost`]. Does not advance the time (several
    /// rings share a liner): call [`Self::advance`] once per crank step.
    pub fn deposit(&mut self, s_top_start: f64, s_top_end: f64, dx: f64, contact_pressure: &[f64], mu: f64) {
        let (a0, a1) = if s_top_start <= s_top_end {
            (s_top_start, s_top_end)
        } else {
            (s_top_end, s_top_start)
        };
        if !(dx > 0.0) || !(a1 > a0) {
            return;
        }
        let nb = self.integral.len();
        for (i, &p) in contact_pressure.iter().enumerate() {
            let p = p.max(0.0);
            if p == 0.0 {
                continue;
            }
            let c0 = i as f64 * dx;
            let c1 = c0 + dx;
            // total ∫ over s = |A| |C|; bins touched: [a0 + c0, a1 + c1]
            let total = (a1 - a0) * dx * p * mu;
            let lo = ((a0 + c0 - self.s0) / self.ds).floor();
            let hi = ((a1 + c1 - self.s0) / self.ds).ceil();
            let mut inside = 0.0;
            let jlo = lo.max(0.0) as usize;
            let jhi = (hi.min(nb as f64)).max(0.0) as usize;
            for j in jlo..jhi {
                let b0 = self.s0 + j as f64 * self.ds;
                // local coordinates about the bin start keep the ramps' arguments small
                let v = box_box_bin(a0 - b0, a1 - b0, c0, c1, 0.0, self.ds) * p * mu;
                self.integral[j] += v / self.ds;
                inside += v;
            }
            self.lost += total - inside;
        }
    }

    /// Advance the simulated time by `dt` s (once per crank step, whatever the number of rings).
    pub fn advance(&mut self, dt: f64) {
        self.time += dt;
    }

    /// Archard integral per bin (bin mean), J/m².
    pub fn integral(&self) -> &[f64] {
        &self.integral
    }

    /// Archard integral × area that fell outside the grid, J/m (per unit circumference).
    pub fn lost(&self) -> f64 {
        self.lost
    }

    /// Simulated time gathered, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Wear load per bin, W/m² (thesis 2.18 over the simulated time; 0 before any time has passed).
    pub fn wear_load(&self) -> Vec<f64> {
        let t = self.time;
        self.integral
            .iter()
            .map(|&i| if t > 0.0 { i / t } else { 0.0 })
            .collect()
    }

    /// Forget what was gathered, including the lost part and the time.
    pub fn reset(&mut self) {
        self.integral.iter_mut().for_each(|v| *v = 0.0);
        self.lost = 0.0;
        self.time = 0.0;
    }

    /// Bin centre positions, m.
    pub fn centres(&self) -> Vec<f64> {
        (0..self.integral.len())
            .map(|j| self.s0 + (j as f64 + 0.5) * self.ds)
            .collect()
    }

    /// Worn volume after `t_acc` s, m³: Σ depth ds × π D.
    pub fn volume(&self, t_acc: f64, bore: f64) -> f64 {
        let s: f64 = self.integral.iter().sum();
        self.law.depth(s, self.time, t_acc) * self.ds * std::f64::consts::PI * bore
    }

    /// The worn liner after a running time `t_acc` s (thesis 2.19 per bin).
    pub fn profile(&self, t_acc: f64) -> LinerProfile {
        LinerProfile {
            s0: self.s0,
            ds: self.ds,
            depth: self
                .integral
                .iter()
                .map(|&i| self.law.depth(i, self.time, t_acc))
                .collect(),
        }
    }
}

/// A worn liner: wear depth per bin (m, material removed, >= 0), to be **added** to the film gap at the
/// liner position of each face cell.
#[derive(Debug, Clone, PartialEq)]
pub struct LinerProfile {
    /// Start of the first bin, m (liner coordinate, downward).
    pub s0: f64,
    /// Bin width, m.
    pub ds: f64,
    /// Wear depth per bin, m.
    pub depth: Vec<f64>,
}

impl LinerProfile {
    /// Extra gap at liner position `s` (m): linear interpolation between bin centres, constant beyond the
    /// first/last centre, 0 outside the grid.
    pub fn extra_gap(&self, s: f64) -> f64 {
        let n = self.depth.len();
        if n == 0 || !(s >= self.s0 && s <= self.s0 + n as f64 * self.ds) {
            return 0.0;
        }
        let u = (s - self.s0) / self.ds - 0.5;
        if u <= 0.0 {
            return self.depth[0];
        }
        let j = u.floor() as usize;
        if j + 1 >= n {
            return self.depth[n - 1];
        }
        let t = u - j as f64;
        self.depth[j] * (1.0 - t) + self.depth[j + 1] * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn constant_pressure_and_speed_give_closed_form_depth() {
        let law = ArchardLaw::new(1e-6, 3e9).unwrap();
        let mut r = RingWear::new(law, 10, 0.39e-3).unwrap();
        let (p, mu, u, dt) = (2e6, 0.1, 7.0, 1e-5);
        let n = 1234;
        for _ in 0..n {
            r.deposit(-u * dt, &[p; 10], mu, dt);
        }
        let t_acc = 3600.0 * 100.0;
        // thesis 2.18–2.19: W_L = p μ |U| for constant p, U; h = k/H W_L t_acc
        let expect = 1e-6 / 3e9 * p * mu * u * t_acc;
        for h in r.depth(t_acc) {
            assert!((h - expect).abs() < 1e-12 * expect, "{h} vs {expect}");
        }
        for w in r.wear_load() {
            assert!((w - p * mu * u).abs() < 1e-12 * p * mu * u);
        }
        // uniform wear leaves the face shape unchanged
        let prof: Vec<f64> = (0..10).map(|i| 1e-6 * (i as f64 - 4.5).powi(2)).collect();
        let worn = r.worn_profile(&prof, t_acc);
        let lo = prof.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(worn.iter().zip(&prof).all(|(w, p)| (w - (p - lo)).abs() < 1e-18));
        assert!((acceleration_factor(t_acc, r.time()) - t_acc / (n as f64 * dt)).abs() < 1e-6);
    }

    /// One ring with random contact pressures moving back and forth by random steps over a liner grid.
    fn random_run(seed: u64, liner: &mut LinerWear, ring: &mut RingWear, dx: f64, steps: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut s = 5e-3;
        let mut p = vec![0.0; ring.integral().len()];
        for _ in 0..steps {
            let mut ds: f64 = rng.random_range(-1.0e-3..1.0e-3);
            // stay on the stroke [2, 150] mm (the grids below cover it)
            if !(2e-3..150e-3).contains(&(s + ds)) {
                ds = -ds;
            }
            for v in p.iter_mut() {
                *v = if rng.random_range(0.0..1.0) < 0.3 {
                    0.0
                } else {
                    rng.random_range(0.0..5e6)
                };
            }
            liner.deposit(s, s + ds, dx, &p, 0.12);
            ring.deposit(ds, &p, 0.12, 1e-5);
            liner.advance(1e-5);
            s += ds;
        }
    }

    #[test]
    fn liner_and_ring_share_the_archard_integral() {
        let dx = 0.1e-3;
        let (kr, hr, kl, hl) = (2e-6, 6e9, 5e-6, 2.5e9);
        let mut liner = LinerWear::new(ArchardLaw::new(kl, hl).unwrap(), 0.0, 0.5e-3, 400).unwrap();
        let mut ring = RingWear::new(ArchardLaw::new(kr, hr).unwrap(), 39, dx).unwrap();
        random_run(7, &mut liner, &mut ring, dx, 3000);
        let ring_total: f64 = ring.integral().iter().sum::<f64>() * dx;
        let liner_total: f64 = liner.integral().iter().sum::<f64>() * 0.5e-3;
        // every deposit lands in a bin (the grid covers the travel): equal to rounding
        assert!(liner.lost().abs() < 1e-12 * ring_total, "lost {}", liner.lost());
        assert!(
            (liner_total - ring_total).abs() < 1e-12 * ring_total,
            "{liner_total} vs {ring_total}"
        );
        // so the worn volumes are in the ratio of k/H
        let (vl, vr) = (liner.volume(1e5, 0.13), ring.volume(1e5, 0.13));
        assert!(((vl / vr) / ((kl / hl) / (kr / hr)) - 1.0).abs() < 1e-12);
        // a short grid loses the rest, and counts it
        let mut short = LinerWear::new(ArchardLaw::new(kl, hl).unwrap(), 0.0, 0.5e-3, 20).unwrap();
        let mut ring2 = RingWear::new(ArchardLaw::new(kr, hr).unwrap(), 39, dx).unwrap();
        random_run(7, &mut short, &mut ring2, dx, 3000);
        let kept: f64 = short.integral().iter().sum::<f64>() * 0.5e-3;
        assert!(short.lost() > 0.0 && kept > 0.0);
        assert!((kept + short.lost() - ring_total).abs() < 1e-12 * ring_total);
    }

    #[test]
    fn uniform_face_sweep_gives_trapezoid() {
        // a face of height b with uniform pressure sweeps from s = 0 to S at constant speed: a liner point
        // s is under the face for a travel min(s, b, S − s + b, S) (clipped at 0): I(s) = p μ × that.
        let (b, big_s, p, mu) = (3.9e-3, 40e-3, 1e6, 0.1);
        let cells = 39;
        let dx = b / cells as f64;
        let ds = 0.25e-3;
        let law = ArchardLaw::new(1e-6, 1e9).unwrap();
        let mut liner = LinerWear::new(law, -1e-3, ds, 200).unwrap();
        let steps = 777; // step ends do not fall on bin edges
        for i in 0..steps {
            let a = big_s * i as f64 / steps as f64;
            let e = big_s * (i + 1) as f64 / steps as f64;
            liner.deposit(a, e, dx, &vec![p; cells], mu);
        }
        let cover = |s: f64| s.min(b).min(big_s + b - s).min(big_s).max(0.0);
        for (j, &v) in liner.integral().iter().enumerate() {
            let s0 = -1e-3 + j as f64 * ds;
            // bin mean of the trapezoid by fine midpoint rule: the kinks make it O(h²) ~ 1e-8 relative
            let m = 2000;
            let mean = (0..m)
                .map(|k| cover(s0 + (k as f64 + 0.5) * ds / m as f64))
                .sum::<f64>()
                / m as f64;
            assert!(
                (v - p * mu * mean).abs() < 1e-6 * p * mu * b,
                "bin {j}: {v} vs {}",
                p * mu * mean
            );
        }
    }

    #[test]
    fn bins_do_not_depend_on_step_boundaries_or_grid() {
        let law = ArchardLaw::new(1e-6, 1e9).unwrap();
        let dx = 0.1e-3;
        let p: Vec<f64> = (0..30).map(|i| 1e6 * (1.0 + (i as f64 * 0.4).sin())).collect();
        let run = |cuts: &[f64], ds: f64, n: usize| {
            let mut l = LinerWear::new(law, 0.0, ds, n).unwrap();
            for w in cuts.windows(2) {
                l.deposit(w[0], w[1], dx, &p, 0.1);
            }
            l
        };
        // one step vs 13 irregular steps over the same travel (pressure held): identical deposits
        let one = run(&[1e-3, 9.3e-3], 0.4e-3, 40);
        let mut cuts = vec![1e-3];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..12 {
            let last = *cuts.last().unwrap();
            cuts.push(last + rng.random_range(0.1e-3..0.9e-3));
        }
        cuts.push(9.3e-3);
        cuts.sort_by(f64::total_cmp);
        let many = run(&cuts, 0.4e-3, 40);
        let scale = one.integral().iter().cloned().fold(0.0, f64::max);
        for (a, b) in one.integral().iter().zip(many.integral()) {
            assert!((a - b).abs() < 1e-12 * scale, "{a} vs {b}");
        }
        // a grid twice as fine averages back to the coarse one exactly (bins are exact overlap means)
        let fine = run(&cuts, 0.2e-3, 80);
        for (j, a) in one.integral().iter().enumerate() {
            let f = 0.5 * (fine.integral()[2 * j] + fine.integral()[2 * j + 1]);
            assert!((a - f).abs() < 1e-12 * scale, "bin {j}: {a} vs {f}");
        }
    }

    #[test]
    fn worn_liner_profile_adds_to_the_gap() {
        let law = ArchardLaw::new(1e-6, 1e9).unwrap();
        let mut l = LinerWear::new(law, 0.0, 1e-3, 10).unwrap();
        l.deposit(2e-3, 5e-3, 0.5e-3, &[1e6; 4], 0.1);
        l.advance(1e-3);
        let prof = l.profile(1e3);
        assert!(prof.depth.iter().all(|&d| d >= 0.0));
        assert!(prof.extra_gap(4.5e-3) > 0.0 && prof.extra_gap(0.5e-3) == 0.0);
        assert_eq!(prof.extra_gap(-1e-3), 0.0);
        // at a bin centre the interpolation returns the bin
        assert!((prof.extra_gap(4.5e-3) - prof.depth[4]).abs() < 1e-18);
        assert!(matches!(
            ArchardLaw::new(1e-6, 0.0),
            Err(WearError::Invalid { what: "hardness", .. })
        ));
        assert!(LinerWear::new(law, 0.0, 0.0, 10).is_err());
        l.reset();
        assert!(l.integral().iter().all(|&v| v == 0.0) && l.time() == 0.0 && l.wear_load()[4] == 0.0);
    }
}
