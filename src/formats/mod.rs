//! Scan-file readers: one module per instrument format, one [`Scan`] out.
//!
//! [`read`] picks the reader from the file extension (case-insensitive). Every reader parses from a
//! byte slice (`parse(path, bytes, options)`), so tests can truncate or corrupt real fixtures in memory;
//! `path` is used only in error messages and as the scan's source. Heights come out in metres with the
//! conventions of [`crate::surface`] (`(ny, nx)`, rows = y, NaN = not measured).
use crate::surface::{Scan, SurfaceError};
use std::path::{Path, PathBuf};

pub mod al3d;
pub(crate) mod bytes;
pub mod metropro;
pub mod nms;
pub mod npy;
pub mod opd;
pub mod plu;
pub mod sdf;
pub mod sur;
pub mod text;
pub mod tmd;
pub mod x3p;

/// A scan file could not be read. Every variant names the file and says what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read file: {source}")]
    Io {
        /// the file
        path: PathBuf,
        /// cause
        source: std::io::Error,
    },
    /// No reader for this extension.
    #[error("{path}: unknown scan format {ext:?}; topo reads {SUPPORTED}")]
    UnknownFormat {
        /// the file
        path: PathBuf,
        /// its extension
        ext: String,
    },
    /// The file does not start the way this format must.
    #[error("{path}: not a {format} file: {detail}")]
    BadMagic {
        /// the file
        path: PathBuf,
        /// format tried
        format: &'static str,
        /// what was found instead
        detail: String,
    },
    /// The file ends before the data its header declares.
    #[error("{path}: truncated {format} file: {detail}")]
    Truncated {
        /// the file
        path: PathBuf,
        /// format
        format: &'static str,
        /// expected vs found sizes
        detail: String,
    },
    /// A header field is missing or impossible (zero spacing, negative size, unknown data type…).
    #[error("{path}: {format} header field `{field}`: {detail}")]
    BadHeader {
        /// the file
        path: PathBuf,
        /// format
        format: &'static str,
        /// header field name
        field: String,
        /// what is wrong and how to fix it
        detail: String,
    },
    /// Every point is non-measured or NaN.
    #[error("{path}: no valid height in the data (all {n} points are non-measured or NaN)")]
    NoValidData {
        /// the file
        path: PathBuf,
        /// number of points
        n: usize,
    },
    /// Anything else specific to a format (bad XML, bad zip entry, wrong checksum on request…).
    #[error("{path}: {format}: {detail}")]
    Invalid {
        /// the file
        path: PathBuf,
        /// format
        format: &'static str,
        /// details
        detail: String,
    },
    /// The grid spacing the reader found is unusable.
    #[error("{path}: {source}")]
    Surface {
        /// the file
        path: PathBuf,
        /// cause
        source: SurfaceError,
    },
}

/// What every reader can be told beyond the file itself (spacing and unit for the text formats, which
/// carry no header; which points of an annotated scan to evaluate).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// Grid spacing (dx, dy) in metres, for formats that do not store it (plain text matrices).
    pub spacing: Option<(f64, f64)>,
    /// Multiply heights by this to get metres, for formats that do not store the unit (default 1e-6: µm).
    pub z_scale: Option<f64>,
    /// Points inside the annotated regions of a scan's annotation mask (X3P `bindata/mask.png`).
    pub annotated: AnnotatedRegions,
}

/// What to do with the points inside annotated regions of an annotation mask (e.g. the regions an
/// examiner marked as damaged on an X3P scan). Points that were not measured are never evaluated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum AnnotatedRegions {
    /// Evaluate every measured point; the mask is read and reported only (as Gwyddion and MountainsMap
    /// show all measured points).
    #[default]
    Include,
    /// Treat the points of annotated regions as not measured (NaN), so that no parameter sees them.
    Exclude,
}

/// Extensions topo reads, for messages.
pub const SUPPORTED: &str =
    ".x3p .sdf .sur .plu .dat (Zygo MetroPro) .al3d .opd .nms .tmd .txt/.asc/.csv (matrix) .xyz .npy";

/// Read a scan file, choosing the reader from its extension.
///
/// # Errors
/// [`FormatError::UnknownFormat`] for an extension no reader handles, [`FormatError::Io`] when the file
/// cannot be read, and the reader's own errors.
pub fn read(path: &Path, options: &ReadOptions) -> Result<Scan, FormatError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let parse: fn(&Path, &[u8], &ReadOptions) -> Result<Scan, FormatError> = match ext.as_str() {
        "x3p" => x3p::parse,
        "sdf" => sdf::parse,
        "sur" => sur::parse,
        "plu" | "plux" => plu::parse,
        "dat" => metropro::parse,
        "al3d" => al3d::parse,
        "opd" => opd::parse,
        "nms" => nms::parse,
        "tmd" => tmd::parse,
        "txt" | "asc" | "csv" => text::parse_matrix,
        "xyz" => text::parse_xyz,
        "npy" => npy::parse,
        _ => {
            return Err(FormatError::UnknownFormat {
                path: path.to_path_buf(),
                ext,
            })
        }
    };
    let bytes = std::fs::read(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(path, &bytes, options)
}

/// Whether [`read`] has a reader for this path's extension.
pub fn is_supported(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    matches!(
        ext.as_str(),
        "x3p"
            | "sdf"
            | "sur"
            | "plu"
            | "plux"
            | "dat"
            | "al3d"
            | "opd"
            | "nms"
            | "tmd"
            | "txt"
            | "asc"
            | "csv"
            | "xyz"
            | "npy"
    )
}

/// The scan id used across tables: the file stem.
pub fn scan_id(path: &Path) -> String {
    path.file_stem().and_then(|s| s.to_str()).unwrap_or("scan").to_string()
}
