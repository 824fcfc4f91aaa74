//! The oil film on the liner along the stroke: what each ring leaves behind is what the next ring passing
//! that point is supplied with (the oil-transport chain of the ring pack, physics.md §5 "Oil supply").
//!
//! The liner is cut into equal cells along the bore axis (z, m, measured downward from a fixed origin).
//! A ring edge sweeping the interval [a, b] in a step reads the overlap-weighted mean film over it and
//! deposits its film with a conservative remap: a cell partly swept keeps its old film on the unswept
//! part, so the stored oil volume never depends on where the step boundaries fall.

/// Oil film on the liner: a piecewise-constant thickness (m) over [0, length], stored as segments.
///
/// Deposits replace the film exactly over the swept interval; segments shorter than the resolution `dz`
/// are merged with a neighbour by a volume-weighted mean, which keeps the oil volume exact and the
/// segment count bounded (about length / dz).
#[derive(Debug, Clone, PartialEq)]
pub struct LinerFilm {
    /// Breakpoints, increasing, from 0 to length (one more than `h`).
    x: Vec<f64>,
    /// Film of each segment, m.
    h: Vec<f64>,
    dz: f64,
}

impl LinerFilm {
    /// A liner of `length` (m) with resolution length / `cells`, all holding `initial` film (m).
    pub fn new(length: f64, cells: usize, initial: f64) -> Self {
        LinerFilm {
            x: vec![0.0, length],
            h: vec![initial.max(0.0)],
            dz: length / cells.max(1) as f64,
        }
    }

    /// Resolution (shortest kept segment), m.
    pub fn dz(&self) -> f64 {
        self.dz
    }

    /// Liner length, m.
    pub fn length(&self) -> f64 {
        self.x[self.x.len() - 1]
    }

    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.h.len()
    }

    /// Clamp to the liner.
    fn clamp(&self, a: f64, b: f64) -> (f64, f64) {
        let l = self.length();
        let (a, b) = (a.min(b), a.max(b));
        (a.clamp(0.0, l), b.clamp(0.0, l))
    }

    /// Index of the segment holding s.
    fn seg(&self, s: f64) -> usize {
        (self.x.partition_point(|&v| v <= s)).clamp(1, self.h.len()) - 1
    }

    /// Mean film over [a, b] (m; the film at a when a == b), clamped to the liner.
    pub fn read(&self, a: f64, b: f64) -> f64 {
        let (a, b) = self.clamp(a, b);
        if b <= a {
            return self.h[self.seg(a)];
        }
        self.volume(a, b) / (b - a)
    }

    /// Oil volume per unit circumference over [a, b], m² (film × length).
    pub fn volume(&self, a: f64, b: f64) -> f64 {
        let (a, b) = self.clamp(a, b);
        let mut v = 0.0;
        let mut k = self.seg(a);
        while k < self.h.len() && self.x[k] < b {
            v += self.h[k] * (b.min(self.x[k + 1]) - a.max(self.x[k])).max(0.0);
            k += 1;
        }
        v
    }

    /// Split the segment holding `s` at `s` (no-op at a breakpoint); returns the breakpoint index of s.
    fn split(&mut self, s: f64) -> usize {
        let k = self.seg(s);
        if self.x[k] == s {
            return k;
        }
        if self.x[k + 1] == s {
            return k + 1;
        }
        self.x.insert(k + 1, s);
        self.h.insert(k + 1, self.h[k]);
        k + 1
    }

    /// The exact record: breakpoints (one more than films) and the film of each segment, m.
    pub fn segments_exact(&self) -> (Vec<f64>, Vec<f64>) {
        (self.x.clone(), self.h.clone())
    }

    /// Replace the whole record by an exact record of [`Self::segments_exact`] of a liner of the same length
    /// and resolution; false (record unchanged) otherwise.
    pub fn set_segments(&mut self, x: &[f64], h: &[f64], dz: f64) -> bool {
        if x.len() != h.len() + 1 || h.is_empty() || x[0] != 0.0 || x[x.len() - 1] != self.length() || dz != self.dz {
            return false;
        }
        self.x = x.to_vec();
        self.h = h.to_vec();
        true
    }

    /// Replace the whole record by `cells.len()` equal cells holding the given films (m; negative read as 0).
    pub fn set_cells(&mut self, cells: &[f64]) {
        if cells.is_empty() {
            return;
        }
        let (l, n) = (self.length(), cells.len());
        self.x = (0..=n)
            .map(|k| if k == n { l } else { l * k as f64 / n as f64 })
            .collect();
        self.h = cells.iter().map(|h| h.max(0.0)).collect();
    }

    /// Take all the oil off [a, b] (clamped to the liner), returning its volume per circumference, m².
    pub fn take(&mut self, a: f64, b: f64) -> f64 {
        let v = self.volume(a, b);
        self.deposit(a, b, 0.0);
        v
    }

    /// Lay a film `h` (m) over [a, b], replacing what was there.
    pub fn deposit(&mut self, a: f64, b: f64, h: f64) {
        let (a, b) = self.clamp(a, b);
        if b <= a {
            return;
        }
        let i = self.split(a);
        let j = self.split(b);
        // segments i..j become one
        self.x.drain(i + 1..j);
        self.h.drain(i + 1..j);
        self.h[i] = h.max(0.0);
        self.coarsen(i);
    }

    /// Merge segments m and m+1 (volume-weighted mean: the oil volume is unchanged).
    fn merge(&mut self, m: usize) {
        let (l1, l2) = (self.x[m + 1] - self.x[m], self.x[m + 2] - self.x[m + 1]);
        self.h[m] = if l1 + l2 > 0.0 {
            (self.h[m] * l1 + self.h[m + 1] * l2) / (l1 + l2)
        } else {
            self.h[m]
        };
        self.h.remove(m + 1);
        self.x.remove(m + 1);
    }

    /// Keep the segment count bounded around the new segment i: slivers of neighbours left by the splits
    /// go into it, and a new segment shorter than dz joins the neighbour with which it stays within 2 dz
    /// (consecutive short sweeps of one ring edge add up to segments of dz..2dz; a lone short deposit
    /// between long segments stays, so no film is smeared over more than 2 dz).
    fn coarsen(&mut self, mut i: usize) {
        let len = |f: &Self, k: usize| f.x[k + 1] - f.x[k];
        let sliver = 1e-3 * self.dz;
        if i + 1 < self.h.len() && len(self, i + 1) < sliver {
            self.merge(i);
        }
        if i > 0 && len(self, i - 1) < sliver {
            self.merge(i - 1);
            i -= 1;
        }
        let li = len(self, i);
        if li >= self.dz {
            return;
        }
        let left = (i > 0).then(|| len(self, i - 1) + li).filter(|&u| u <= 2.0 * self.dz);
        let right = (i + 1 < self.h.len())
            .then(|| len(self, i + 1) + li)
            .filter(|&u| u <= 2.0 * self.dz);
        match (left, right) {
            (Some(l), Some(r)) if r < l => self.merge(i),
            (Some(_), _) => self.merge(i - 1),
            (None, Some(_)) => self.merge(i),
            (None, None) => {}
        }
    }

    /// Add a volume per circumference `v` (m²) spread uniformly over [a, b] (a sliver of 1 nm when a == b):
    /// the film there thickens by v / (b − a). Unlike [`Self::deposit`] it never removes oil, so a ring
    /// edge laying its outflow where some film remains (across a stroke reversal) conserves it.
    pub fn add(&mut self, a: f64, b: f64, v: f64) {
        let (mut a, mut b) = self.clamp(a, b);
        if b - a < 1e-9 {
            (a, b) = ((b - 1e-9).max(0.0), (a + 1e-9).min(self.length()));
        }
        if b <= a || v == 0.0 {
            return;
        }
        let i = self.split(a);
        let j = self.split(b);
        let dh = v / (b - a);
        for k in i..j {
            self.h[k] = (self.h[k] + dh).max(0.0);
        }
        self.coarsen(j - 1);
        self.coarsen(i.min(self.h.len() - 1));
    }

    /// Remove a volume per circumference `v` (m², e.g. evaporated) spread uniformly in thickness over
    /// [a, b], never below zero film; returns the volume actually removed.
    pub fn remove(&mut self, a: f64, b: f64, v: f64) -> f64 {
        let (a, b) = self.clamp(a, b);
        if b <= a || v <= 0.0 {
            return 0.0;
        }
        let dh = v / (b - a);
        let mut removed = 0.0;
        let mut k = self.seg(a);
        while k < self.h.len() && self.x[k] < b {
            let w = (b.min(self.x[k + 1]) - a.max(self.x[k])).max(0.0);
            let len = self.x[k + 1] - self.x[k];
            if w > 0.0 && len > 0.0 {
                // thin the overlapped part, spread over the segment (resolution dz: exact in volume)
                let take = (dh * w).min(self.h[k] * len);
                // (h len)/len can round to just above h: never leave a film below zero
                self.h[k] = (self.h[k] - take / len).max(0.0);
                removed += take;
            }
            k += 1;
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
    fn add_conserves_volume_also_on_slivers() {
        let mut f = LinerFilm::new(0.1, 100, 1e-6);
        f.add(0.03, 0.05, 2e-8);
        f.add(0.07, 0.07, 1e-9); // a reversal sliver
        let expect = 1e-6 * 0.1 + 2e-8 + 1e-9;
        assert!((f.volume(0.0, 0.1) / expect - 1.0).abs() < 1e-12);
        assert!((f.read(0.035, 0.045) - 2e-6).abs() < 1e-15);
    }

    #[test]
    fn remove_never_goes_negative() {
        let mut f = LinerFilm::new(0.1, 10, 1e-6);
        f.deposit(0.0, 0.05, 1e-6);
        let got = f.remove(0.0, 0.05, 1.0);
        assert!((got - 0.05e-6).abs() < 1e-18);
        assert!(f.volume(0.0, 0.05).abs() < 1e-18 && (f.volume(0.05, 0.1) - 0.05e-6).abs() < 1e-18);
    }

    #[test]
    fn removing_everything_leaves_no_negative_film() {
        // (h len)/len rounds above h for some h and len: 2000 segments of awkward lengths and films, all
        // removed, must leave no negative film (a ring fed a film of -1e-27 m stopped a run).
        let mut f = LinerFilm::new(0.2, 100_000, 0.0);
        let mut z = 0.0;
        for k in 0..2000 {
            let len = 1e-4 * (1.0 + (k as f64 * 0.7).sin().abs()) / 3.0;
            f.deposit(z, z + len, 1e-7 * (1.0 + (k as f64 * 1.3).cos().abs()) / 7.0);
            z += len;
        }
        let before = f.volume(0.0, 0.2);
        f.remove(0.0, 0.2, 1.0);
        // what rounding leaves is of the order of 1e-16 of each film, never below zero
        assert!(
            f.volume(0.0, 0.2) <= 1e-15 * before,
            "{:e} of {before:e} left",
            f.volume(0.0, 0.2)
        );
        let smallest = f.h.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        assert!(smallest >= 0.0, "smallest film {smallest:e}");
    }

    #[test]
    fn segments_stay_bounded_and_volume_exact_under_many_short_deposits() {
        // A stroke of 10^4 tiny sweeps with varying films: the count stays ~length/dz, volume exact.
        let mut f = LinerFilm::new(0.2, 100, 1e-6);
        let mut expect = 1e-6 * 0.2;
        let n = 10_000;
        for k in 0..n {
            let (a, b) = (
                0.02 + 0.15 * k as f64 / n as f64,
                0.02 + 0.15 * (k + 1) as f64 / n as f64,
            );
            let h = 1e-6 * (1.0 + 0.5 * (k as f64 * 0.01).sin());
            expect += (h - f.read(a, b)) * (b - a);
            f.deposit(a, b, h);
        }
        assert!(f.segments() <= 2 * 100 + 4, "{} segments", f.segments());
        assert!(
            (f.volume(0.0, 0.2) / expect - 1.0).abs() < 1e-12,
            "{} vs {expect}",
            f.volume(0.0, 0.2)
        );
    }
}
