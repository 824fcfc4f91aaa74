//! Height maps and their conditioning: form removal and the ISO 16610 filters.
//!
//! Principal types: [`HeightMap`] (the measured heights on a regular grid, with validity mask and spacing)
//! and [`Scan`] (a height map plus where it came from). Conventions, used everywhere in topo:
//!
//! * heights are metres, stored as `f64` in an `ndarray::Array2` of shape `(ny, nx)`: **rows are y**,
//!   columns are x; row 0 is the first profile in the file;
//! * `dx` is the spacing between columns, `dy` between rows, in metres; the field size is `nx*dx` by
//!   `ny*dy` (each point represents one cell);
//! * non-measured points are `false` in the mask and hold `NaN` in the heights; every routine is
//!   mask-aware (ignores them) unless its doc says otherwise.
use ndarray::Array2;
use std::collections::BTreeMap;
use std::path::PathBuf;

pub mod filter;
pub mod level;

/// A surface operation could not be carried out on this height map.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SurfaceError {
    /// Spacing is zero, negative or not finite.
    #[error("invalid grid spacing dx = {dx} m, dy = {dy} m: both must be positive and finite")]
    BadSpacing {
        /// column spacing, m
        dx: f64,
        /// row spacing, m
        dy: f64,
    },
    /// Too few valid points for the operation.
    #[error("{what}: needs at least {needed} valid points, the map has {have}")]
    TooFewPoints {
        /// the operation
        what: &'static str,
        /// required
        needed: usize,
        /// present
        have: usize,
    },
    /// The mask and height shapes differ.
    #[error("mask shape {mask:?} differs from heights shape {heights:?}")]
    ShapeMismatch {
        /// heights shape (ny, nx)
        heights: (usize, usize),
        /// mask shape (ny, nx)
        mask: (usize, usize),
    },
    /// A parameter is outside its domain (e.g. a cut-off not larger than the spacing).
    #[error("{what}: {detail}")]
    BadArgument {
        /// the operation or parameter
        what: &'static str,
        /// what is wrong and what is allowed
        detail: String,
    },
}

/// Heights on a regular grid: metres, `(ny, nx)` with rows = y, NaN where not measured.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    heights: Array2<f64>,
    valid: Array2<bool>,
    dx: f64,
    dy: f64,
}

impl HeightMap {
    /// Build from heights (m, `(ny, nx)`) and spacing (m). Non-finite heights become non-measured points
    /// (mask `false`, value NaN).
    ///
    /// # Errors
    /// [`SurfaceError::BadSpacing`] for non-positive or non-finite spacing.
    pub fn new(mut heights: Array2<f64>, dx: f64, dy: f64) -> Result<Self, SurfaceError> {
        if !(dx.is_finite() && dy.is_finite() && dx > 0.0 && dy > 0.0) {
            return Err(SurfaceError::BadSpacing { dx, dy });
        }
        heights.mapv_inplace(|z| if z.is_finite() { z } else { f64::NAN });
        let valid = heights.mapv(|z| z.is_finite());
        Ok(Self { heights, valid, dx, dy })
    }

    /// Build with an explicit validity mask (`true` = measured). Points masked out, or non-finite, are
    /// stored as NaN.
    ///
    /// # Errors
    /// [`SurfaceError::ShapeMismatch`], [`SurfaceError::BadSpacing`].
    pub fn with_mask(mut heights: Array2<f64>, mask: &Array2<bool>, dx: f64, dy: f64) -> Result<Self, SurfaceError> {
        if heights.dim() != mask.dim() {
            return Err(SurfaceError::ShapeMismatch {
                heights: heights.dim(),
                mask: mask.dim(),
            });
        }
        ndarray::Zip::from(&mut heights).and(mask).for_each(|z, &m| {
            if !m {
                *z = f64::NAN
            }
        });
        Self::new(heights, dx, dy)
    }

    /// Heights in metres, `(ny, nx)`, NaN at non-measured points.
    pub fn heights(&self) -> &Array2<f64> {
        &self.heights
    }

    /// Validity mask, `true` = measured.
    pub fn valid(&self) -> &Array2<bool> {
        &self.valid
    }

    /// Column spacing (x), m.
    pub fn dx(&self) -> f64 {
        self.dx
    }

    /// Row spacing (y), m.
    pub fn dy(&self) -> f64 {
        self.dy
    }

    /// Number of columns (x).
    pub fn nx(&self) -> usize {
        self.heights.ncols()
    }

    /// Number of rows (y).
    pub fn ny(&self) -> usize {
        self.heights.nrows()
    }

    /// Number of measured points.
    pub fn n_valid(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }

    /// Whether every point is measured.
    pub fn is_complete(&self) -> bool {
        // Blocks folded with & (vectorises) rather than a per-point early-exit loop: the streaming kernels
        // ask this before every pass, and at 2048² the per-point loop cost as much as a pass over the heights.
        match self.valid.as_slice_memory_order() {
            Some(s) => s.chunks(4096).all(|c| c.iter().fold(true, |a, &v| a & v)),
            None => self.valid.iter().all(|&v| v),
        }
    }

    /// The measured heights in row-major order (m).
    pub fn valid_heights(&self) -> Vec<f64> {
        self.heights.iter().copied().filter(|z| z.is_finite()).collect()
    }

    /// Replace the heights, keeping spacing; non-finite values become non-measured.
    pub fn map_heights(&self, heights: Array2<f64>) -> Self {
        assert_eq!(heights.dim(), self.heights.dim(), "map_heights: shape must not change");
        let mut h = heights;
        ndarray::Zip::from(&mut h).and(&self.valid).for_each(|z, &m| {
            if !m || !z.is_finite() {
                *z = f64::NAN
            }
        });
        let valid = h.mapv(|z| z.is_finite());
        Self {
            heights: h,
            valid,
            dx: self.dx,
            dy: self.dy,
        }
    }
}

/// A height map with where it came from.
#[derive(Debug, Clone)]
pub struct Scan {
    /// Identifier: the file stem, unique within a batch.
    pub id: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// Format name as topo reads it (`"x3p"`, `"sdf"`, `"sur"`, …).
    pub format: &'static str,
    /// Instrument as the file states it (manufacturer, model, serial), if any.
    pub instrument: Option<String>,
    /// Other header fields worth keeping (date, objective, comment…), by name.
    pub metadata: BTreeMap<String, String>,
    /// The heights.
    pub map: HeightMap,
}
