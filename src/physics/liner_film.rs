//! The oil film on the liner along the stroke: what each ring leaves behind is what the next ring passing
//! that point is supplied with (the oil-transport chain of the ring pack, physics.md §5 "Oil supply").
//!
//! The liner is cut into equal cells along the bore axis (z, m, measured downward from a fixed origin).
//! A ring edge sweeping the interval [a, b] in a step reads the overlap-weighted mean film over it and
//! deposits its film with a conservative remap: a cell partly swept keeps its old film on the unswept
//! part, so the stored oil volume never depends on where the step boundaries fall.

/// Oil film thickness on the liner per axial cell, m.
#[derive(Debug, Clone, PartialEq)]
pub struct LinerFilm {
    film: Vec<f64>,
    dz: f64,
}

impl LinerFilm {
    /// A liner of `length` (m) in `cells` equal cells, all holding `initial` film (m).
    pub fn new(length: f64, cells: usize, initial: f64) -> Self {
        let cells = cells.max(1);
        LinerFilm {
            film: vec![initial.max(0.0); cells],
            dz: length / cells as f64,
        }
    }

    /// Cell length, m.
    pub fn dz(&self) -> f64 {
        self.dz
    }

    /// Films per cell, m (cell k covers [k dz, (k+1) dz)).
    pub fn cells(&self) -> &[f64] {
        &self.film
    }

    fn range(&self, a: f64, b: f64) -> std::ops::Range<usize> {
        let n = self.film.len();
        let ka = ((a / self.dz).floor().max(0.0) as usize).min(n - 1);
        let kb = ((b / self.dz).floor().max(0.0) as usize).min(n - 1);
        ka..kb + 1
    }

    fn overlap(&self, a: f64, b: f64, k: usize) -> f64 {
        (b.min((k + 1) as f64 * self.dz) - a.max(k as f64 * self.dz)).max(0.0)
    }

    /// Mean film over [a, b] (m; a point read when a == b), clamped to the liner.
    pub fn read(&self, a: f64, b: f64) -> f64 {
        let (a, b) = (a.min(b), a.max(b));
        let (mut num, mut den) = (0.0, 0.0);
        for k in self.range(a, b) {
            let w = self.overlap(a, b, k);
            num += w * self.film[k];
            den += w;
        }
        if den > 0.0 {
            num / den
        } else {
            self.film[self.range(a, a).start]
        }
    }

    /// Lay a film `h` (m) over [a, b]: each cell's film becomes the length-weighted mix of its unswept old
    /// film and `h` (conservative remap).
    pub fn deposit(&mut self, a: f64, b: f64, h: f64) {
        let (a, b) = (a.min(b), a.max(b));
        for k in self.range(a, b) {
            let w = (self.overlap(a, b, k) / self.dz).clamp(0.0, 1.0);
            self.film[k] = (1.0 - w) * self.film[k] + w * h.max(0.0);
        }
    }

    /// Oil volume per unit circumference over [a, b], m² (film × length).
    pub fn volume(&self, a: f64, b: f64) -> f64 {
        let (a, b) = (a.min(b), a.max(b));
        self.range(a, b).map(|k| self.overlap(a, b, k) * self.film[k]).sum()
    }

    /// Remove a volume per circumference `v` (m², e.g. evaporated) spread uniformly in thickness over
    /// [a, b], never below zero film; returns the volume actually removed.
    pub fn remove(&mut self, a: f64, b: f64, v: f64) -> f64 {
        let (a, b) = (a.min(b), a.max(b));
        if b <= a || v <= 0.0 {
            return 0.0;
        }
        let dh = v / (b - a);
        let mut removed = 0.0;
        for k in self.range(a, b) {
            let w = self.overlap(a, b, k);
            let take = (dh * w / self.dz).min(self.film[k]);
            self.film[k] -= take;
            removed += take * self.dz;
        }
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deposit_is_conservative_and_independent_of_step_boundaries() {
        // Laying 2 um over [0.1, 0.3] in one sweep or in 37 uneven pieces stores the same volume:
        // 2e-6 * 0.2 plus the untouched 1 um elsewhere.
        let mut one = LinerFilm::new(1.0, 100, 1e-6);
        one.deposit(0.1, 0.3, 2e-6);
        let mut many = LinerFilm::new(1.0, 100, 1e-6);
        let mut z = 0.1;
        let mut k = 0;
        while z < 0.3 {
            let step = (0.0031 + 0.0017 * ((k % 5) as f64)).min(0.3 - z);
            many.deposit(z, z + step, 2e-6);
            z += step;
            k += 1;
        }
        let expect = 2e-6 * 0.2 + 1e-6 * 0.8;
        for f in [&one, &many] {
            assert!((f.volume(0.0, 1.0) - expect).abs() < 1e-18, "{}", f.volume(0.0, 1.0));
        }
        // Reading inside the swept part returns the laid film.
        assert!((many.read(0.15, 0.25) - 2e-6).abs() < 1e-18);
    }

    #[test]
    fn remove_never_goes_negative() {
        let mut f = LinerFilm::new(0.1, 10, 1e-6);
        let got = f.remove(0.0, 0.05, 1.0);
        assert!((got - 0.05e-6).abs() < 1e-18);
        assert!(f.cells().iter().all(|&h| h >= 0.0));
    }
}
