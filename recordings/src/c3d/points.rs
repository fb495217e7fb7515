//! Where the 3-D points are and how they are stored: the header and the
//! `POINT` parameters combined, checked against the file's length once so
//! that reading a sample cannot fail on bounds.

use super::format::{Words, BLOCK};
use super::{params, C3dError};

/// How coordinates are stored.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Storage {
    /// 16-bit integers times the scale.
    Integer { scale: f64 },
    /// 32-bit floats.
    Float,
}

/// The point data's layout, validated.
#[derive(Debug, Clone)]
pub struct Layout<'a> {
    words: Words<'a>,
    storage: Storage,
    data_offset: usize,
    /// Bytes per frame (points and analog samples).
    stride: usize,
    /// One label per point.
    pub labels: Vec<String>,
    /// Frames in the file.
    pub frames: usize,
    /// The file's number of its first frame.
    pub first_frame: usize,
    /// Frames per second.
    pub rate: f64,
    /// `POINT:UNITS`.
    pub units: String,
    /// Metres per unit of the coordinates.
    pub metres_per_unit: f64,
}

impl<'a> Layout<'a> {
    /// Reads the header and parameters of `bytes`.
    pub fn read(bytes: &'a [u8]) -> Result<Self, C3dError> {
        if bytes.len() < BLOCK {
            return Err(C3dError::TooShort(bytes.len()));
        }
        if bytes[1] != 0x50 {
            return Err(C3dError::NotC3d(bytes[1]));
        }
        let params = params::read(bytes, bytes[0])?;
        let words = params.words;
        // The header block is in range (checked above), so these reads succeed;
        // the fallbacks only keep the code free of unwraps.
        let header_word = |word: usize| words.u16(2 * (word - 1)).unwrap_or(0);
        let header_float = |word: usize| words.f32(2 * (word - 1)).unwrap_or(0.0);

        let points = params
            .count("POINT", "USED")?
            .unwrap_or(usize::from(header_word(2)));
        // Every point takes at least 8 bytes in each frame: a count beyond
        // that cannot be right and must not size an allocation.
        if points.saturating_mul(8) > bytes.len() {
            return Err(C3dError::BadParameter {
                name: "POINT:USED".to_owned(),
                reason: "counts more points than the file can hold",
            });
        }
        let scale = params.number("POINT", "SCALE")?.unwrap_or(header_float(7));
        let rate = params.number("POINT", "RATE")?.unwrap_or(header_float(11));
        if !(rate.is_finite() && rate > 0.0) {
            return Err(C3dError::Rate(rate));
        }
        let storage = if scale < 0.0 {
            Storage::Float
        } else if scale > 0.0 && scale.is_finite() {
            Storage::Integer { scale }
        } else {
            return Err(C3dError::Scale(scale));
        };
        let data_start = params
            .count("POINT", "DATA_START")?
            .unwrap_or(usize::from(header_word(9)));
        if data_start == 0 {
            return Err(C3dError::BadParameter {
                name: "POINT:DATA_START".to_owned(),
                reason: "is block 0 (blocks count from 1)",
            });
        }
        let (first, last) = (header_word(4), header_word(5));
        if last < first {
            return Err(C3dError::NoFrames { first, last });
        }
        let frames = usize::from(last - first) + 1;

        let mut labels = Vec::new();
        if points > 0 {
            let first_labels = params
                .strings("POINT", "LABELS")?
                .ok_or(C3dError::MissingParameter("POINT:LABELS"))?;
            labels.extend(first_labels);
            // More than 255 points continue in LABELS2, LABELS3, …
            let mut n = 2;
            while labels.len() < points {
                match params.strings("POINT", &format!("LABELS{n}"))? {
                    Some(more) => labels.extend(more),
                    None => break,
                }
                n += 1;
            }
            labels.resize(points, String::new());
        }
        let units = params
            .strings("POINT", "UNITS")?
            .and_then(|u| u.into_iter().next())
            .filter(|u| !u.is_empty())
            .unwrap_or_else(|| "mm".to_owned());
        let metres_per_unit = match units.to_ascii_lowercase().as_str() {
            "mm" => 0.001,
            "cm" => 0.01,
            "m" => 1.0,
            _ => return Err(C3dError::Units(units)),
        };

        let size = match storage {
            Storage::Integer { .. } => 2,
            Storage::Float => 4,
        };
        let analog = usize::from(header_word(3));
        let stride = (4 * points + analog) * size;
        let data_offset = (data_start - 1).saturating_mul(BLOCK);
        let available = bytes.len().saturating_sub(data_offset);
        let complete = available.checked_div(stride).unwrap_or(usize::MAX);
        if complete < frames {
            return Err(C3dError::Truncated {
                frame: usize::from(first) + complete,
            });
        }
        Ok(Self {
            words,
            storage,
            data_offset,
            stride,
            labels,
            frames,
            first_frame: usize::from(first),
            rate,
            units,
            metres_per_unit,
        })
    }

    /// Point `index`'s position in every frame, `None` where its residual
    /// marks it invalid. `index` is below the point count.
    pub fn samples(&self, index: usize, marker: &str) -> Result<Vec<Option<[f64; 3]>>, C3dError> {
        (0..self.frames)
            .map(|f| {
                let base = self.data_offset + f * self.stride;
                let sample = match self.storage {
                    Storage::Integer { scale } => {
                        let at = |k: usize| self.words.i16(base + 2 * (4 * index + k));
                        if at(3).unwrap_or(-1) < 0 {
                            None
                        } else {
                            let c = |k| f64::from(at(k).unwrap_or(0)) * scale;
                            Some([c(0), c(1), c(2)])
                        }
                    }
                    Storage::Float => {
                        let at = |k: usize| self.words.f32(base + 4 * (4 * index + k));
                        if at(3).unwrap_or(-1.0) < 0.0 {
                            None
                        } else {
                            let c = |k| at(k).unwrap_or(f64::NAN);
                            Some([c(0), c(1), c(2)])
                        }
                    }
                };
                if sample.is_some_and(|p| p.iter().any(|v| !v.is_finite())) {
                    return Err(C3dError::NotFinite {
                        frame: self.first_frame + f,
                        marker: marker.to_owned(),
                    });
                }
                Ok(sample)
            })
            .collect()
    }
}
