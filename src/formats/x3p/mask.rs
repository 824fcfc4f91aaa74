//! The annotation mask of an X3P file, as the R package x3ptools (CSAFE) writes it and x3ptools and
//! MountainsMap read it: an image `bindata/mask.png` of the scan's size next to the point data, and in
//! `main.xml` a `Record3/Mask` record (not part of the openGPS ISO5436_2.xsd; x3ptools' convention):
//!
//! ```xml
//! <Mask>
//!   <Background>#cd7f32</Background>
//!   <Annotations>
//!     <Annotation color="#1f376c">break-off</Annotation>
//!     <Annotation color="#629d4b"/>            <!-- x3ptools leaves colour-only entries too -->
//!   </Annotations>
//!   <Version>2</Version>
//! </Mask>
//! ```
//!
//! Facts used here (x3ptools `x3p_read`, `x3p_add_mask`, `x3p_mask_legend`; its sample `sample-land.x3p`):
//! * pixel (row i, column j) of the image is point (i, j) of the data: rows = y in file order, x fastest;
//! * the background colour marks points that carry no annotation (x3ptools' default `#cd7f32` when the
//!   record gives none); every other colour is an annotated region, named by the first `Annotation` of
//!   that colour; colours of the image without an `Annotation` are annotated regions too (unnamed);
//! * fully transparent pixels (alpha 0) carry no annotation (x3ptools reads them as "transparent");
//! * an optional `Link` in the record names the image instead of `bindata/mask.png`.
use super::super::FormatError;
use ndarray::Array2;
use std::path::Path;

/// x3ptools' default background colour ("copper"), used when the record gives none.
pub const DEFAULT_BACKGROUND: [u8; 3] = [0xcd, 0x7f, 0x32];

/// Largest mask image decoded, bytes of decoded pixels (a 20k x 20k RGBA image).
const MAX_PIXEL_BYTES: usize = 1600 << 20;

/// One annotated region of a mask: the points of one non-background colour.
#[derive(Debug, Clone, PartialEq)]
pub struct MaskRegion {
    /// The annotation's text (`Record3/Mask/Annotations/Annotation`), or `"unnamed #rrggbb"` for a
    /// colour the record does not name.
    pub name: String,
    /// Its colour, RGB.
    pub color: [u8; 3],
    /// Whether the record names this colour.
    pub named: bool,
    /// Points of the image in this colour.
    pub pixels: usize,
    /// Of those, the points that are measured (finite height).
    pub measured: usize,
}

/// The mask of a scan: which points lie in which annotated region.
#[derive(Debug, Clone, PartialEq)]
pub struct AnnotationMask {
    /// Colour of the points without annotation, RGB.
    pub background: [u8; 3],
    /// The annotated regions: the record's named colours in record order (also those absent from the
    /// image, with 0 points), then unnamed colours in the order they first occur (row-major).
    pub regions: Vec<MaskRegion>,
    /// Per point (ny, nx): 0 = no annotation, k = `regions[k - 1]`.
    labels: Array2<u16>,
}

impl AnnotationMask {
    /// Region label per point `(ny, nx)`: 0 = no annotation, k = `regions[k - 1]`.
    pub fn labels(&self) -> &Array2<u16> {
        &self.labels
    }

    /// Whether point (row i, column j) lies in an annotated region.
    pub fn is_annotated(&self, i: usize, j: usize) -> bool {
        self.labels[(i, j)] != 0
    }

    /// Measured points inside annotated regions.
    pub fn annotated_measured(&self) -> usize {
        self.regions.iter().map(|r| r.measured).sum()
    }

    /// One line for metadata: background and each region with its point counts.
    pub fn describe(&self) -> String {
        let mut s = format!("background {}", hex(self.background));
        for r in &self.regions {
            s.push_str(&format!(
                "; {} ({}): {} points, {} measured",
                r.name,
                hex(r.color),
                r.pixels,
                r.measured
            ));
        }
        s
    }
}

/// What `main.xml` says about the mask.
#[derive(Debug, Default)]
pub(super) struct MaskRecord {
    /// `Record3/Mask` is present.
    pub present: bool,
    /// `Record3/Mask/Background`.
    pub background: Option<String>,
    /// `Record3/Mask/Link`.
    pub link: Option<String>,
    /// `(color attribute, text)` of each `Record3/Mask/Annotations/Annotation`.
    pub annotations: Vec<(Option<String>, String)>,
}

/// `#rrggbb` (or `#rrggbbaa`, alpha ignored), case-insensitive, `#` optional.
pub(super) fn parse_color(s: &str) -> Option<[u8; 3]> {
    let h = s.trim().trim_start_matches('#');
    if !(h.len() == 6 || h.len() == 8) || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let byte = |k: usize| u8::from_str_radix(&h[k..k + 2], 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Build the mask from the record and the image `entry` (PNG bytes) for a scan of `nx` x `ny` points
/// whose heights (row-major, NaN = not measured) are `heights`.
///
/// # Errors
/// [`FormatError::BadHeader`] for a colour that is not `#rrggbb` or an image of another size than the
/// scan, [`FormatError::Invalid`] for an image that is not a readable PNG.
pub(super) fn build(
    path: &Path,
    record: &MaskRecord,
    entry: &str,
    png_bytes: &[u8],
    (nx, ny): (usize, usize),
    heights: &[f64],
) -> Result<AnnotationMask, FormatError> {
    let bad = |field: &str, detail: String| FormatError::BadHeader {
        path: path.to_path_buf(),
        format: super::FORMAT,
        field: field.into(),
        detail,
    };
    let background = match &record.background {
        Some(b) => parse_color(b).ok_or_else(|| {
            bad(
                "Record3/Mask/Background",
                format!("{b:?} is not a colour; write it as #rrggbb"),
            )
        })?,
        None => DEFAULT_BACKGROUND,
    };
    let mut regions: Vec<MaskRegion> = Vec::new();
    // named colours first, in record order; a colour-only entry names nothing (its colour is looked up
    // among the image's colours like any other)
    for (color, text) in &record.annotations {
        let Some(c) = color else { continue };
        let rgb = parse_color(c).ok_or_else(|| {
            bad(
                "Record3/Mask/Annotations/Annotation",
                format!("color {c:?} is not a colour; write it as #rrggbb"),
            )
        })?;
        let name = text.trim();
        if name.is_empty() || rgb == background || regions.iter().any(|r| r.color == rgb) {
            continue;
        }
        regions.push(MaskRegion {
            name: name.to_string(),
            color: rgb,
            named: true,
            pixels: 0,
            measured: 0,
        });
    }

    let (rgba, width, height) = decode_png(path, entry, png_bytes)?;
    if (width, height) != (nx, ny) {
        return Err(bad(
            entry,
            format!(
                "the mask image is {width} x {height} pixels, the scan {nx} x {ny} points (SizeX x SizeY); \
                 a mask must have one pixel per point"
            ),
        ));
    }
    let mut index: std::collections::HashMap<[u8; 3], usize> =
        regions.iter().enumerate().map(|(i, r)| (r.color, i)).collect();
    let mut labels = Array2::<u16>::zeros((ny, nx));
    for (k, (px, label)) in rgba.chunks_exact(4).zip(labels.iter_mut()).enumerate() {
        let rgb = [px[0], px[1], px[2]];
        if px[3] == 0 || rgb == background {
            continue;
        }
        let idx = match index.get(&rgb) {
            Some(&i) => i,
            None => {
                if regions.len() >= u16::MAX as usize {
                    return Err(bad(
                        entry,
                        format!("more than {} colours; an annotation mask has a few", u16::MAX - 1),
                    ));
                }
                regions.push(MaskRegion {
                    name: format!("unnamed {}", hex(rgb)),
                    color: rgb,
                    named: false,
                    pixels: 0,
                    measured: 0,
                });
                index.insert(rgb, regions.len() - 1);
                regions.len() - 1
            }
        };
        *label = (idx + 1) as u16;
        regions[idx].pixels += 1;
        if heights[k].is_finite() {
            regions[idx].measured += 1;
        }
    }
    Ok(AnnotationMask {
        background,
        regions,
        labels,
    })
}

/// Decode a PNG of any colour type and depth to 8-bit RGBA (grey expanded, palette expanded, 16-bit
/// stripped, opaque alpha added): `(pixels, width, height)`.
fn decode_png(path: &Path, entry: &str, bytes: &[u8]) -> Result<(Vec<u8>, usize, usize), FormatError> {
    let broken = |e: String| FormatError::Invalid {
        path: path.to_path_buf(),
        format: super::FORMAT,
        detail: format!("{entry} is not a readable PNG image ({e}); repair it or remove it from the zip"),
    };
    let mut decoder =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: MAX_PIXEL_BYTES });
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| broken(e.to_string()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(|e| broken(e.to_string()))?;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let channels = match frame.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => return Err(broken(format!("colour type {other:?} after expansion"))),
    };
    if frame.bit_depth != png::BitDepth::Eight {
        return Err(broken(format!("bit depth {:?} after expansion", frame.bit_depth)));
    }
    let mut rgba = Vec::with_capacity(w * h * 4);
    for row in buf[..frame.buffer_size()].chunks_exact(frame.line_size) {
        for px in row[..w * channels].chunks_exact(channels) {
            rgba.extend_from_slice(&match channels {
                1 => [px[0], px[0], px[0], 255],
                2 => [px[0], px[0], px[0], px[1]],
                3 => [px[0], px[1], px[2], 255],
                _ => [px[0], px[1], px[2], px[3]],
            });
        }
    }
    Ok((rgba, w, h))
}
