//! Motion capture in C3D (the format of VICON and most optical systems):
//! the mean position of named markers, in metres, at `POINT:RATE`.
//!
//! Written against the published C3D format: 512-byte blocks; the header
//! block (parameter block, point count, analog values per frame, first and
//! last frame, scale, data start, rate); the parameter section
//! ([`params`]); and the 3-D point data, frame after frame, each point as
//! x, y, z and a residual word, in 16-bit integers times `POINT:SCALE` when
//! the scale is positive or in floats when it is negative, followed by the
//! frame's analog samples (skipped). A negative residual marks a sample the
//! cameras did not see.
//!
//! Dropouts of a marker are interpolated linearly between its neighbouring
//! samples and reported ([`Gap`]); a dropout longer than
//! [`MAX_GAP_SECONDS`], or one at the start or end, is an error. Processors:
//! Intel and DEC (see [`format`](mod@format)). Frames in errors are the file's own frame
//! numbers (from the header's first frame).

pub mod format;
mod gaps;
pub mod params;
mod points;

use crate::{Recording, Series};
pub use gaps::Gap;

/// Longest dropout that is interpolated, in seconds.
pub const MAX_GAP_SECONDS: f64 = 0.05;

/// What is wrong with a C3D file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum C3dError {
    /// Shorter than the header block.
    #[error("{0} bytes: a C3D file has at least one 512-byte header block")]
    TooShort(usize),
    /// The header's second byte is not the C3D key 0x50.
    #[error("not a C3D file: byte 2 is 0x{0:02x}, not 0x50")]
    NotC3d(u8),
    /// The parameter section's block is not in the file.
    #[error("the parameter section is said to start at block {block}, the file has {blocks}")]
    ParameterBlock {
        /// The block named by the header.
        block: u8,
        /// Whole blocks in the file.
        blocks: usize,
    },
    /// A processor type other than Intel (84) or DEC (85).
    #[error(
        "processor type {0} is not supported (84 Intel and 85 DEC are; 86 is MIPS, big-endian)"
    )]
    Processor(u8),
    /// A parameter record is malformed.
    #[error("parameter record at byte {offset}: {what}")]
    ParameterRecord {
        /// Byte offset of the record in the file.
        offset: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// A required parameter is missing.
    #[error("the file has no {0} parameter")]
    MissingParameter(&'static str),
    /// A parameter has a value this reader cannot use.
    #[error("parameter {name} {reason}")]
    BadParameter {
        /// `GROUP:NAME`.
        name: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The point rate is not a positive finite number.
    #[error("POINT:RATE is {0}, not a positive number of frames per second")]
    Rate(f64),
    /// The integer scale is zero or not finite.
    #[error("POINT:SCALE is {0}")]
    Scale(f64),
    /// The last frame is before the first.
    #[error("the header's frames {first}..{last} are empty")]
    NoFrames {
        /// First frame.
        first: u16,
        /// Last frame.
        last: u16,
    },
    /// No marker was asked for.
    #[error("no marker named; the file has: {}", .0.join(", "))]
    NoMarkersNamed(Vec<String>),
    /// A marker asked for is not in `POINT:LABELS`.
    #[error("no marker `{marker}`; the file has: {}", available.join(", "))]
    UnknownMarker {
        /// The name asked for.
        marker: String,
        /// The labels of the file.
        available: Vec<String>,
    },
    /// `POINT:UNITS` is not mm, cm or m.
    #[error("POINT:UNITS is `{0}`; mm, cm and m are understood")]
    Units(String),
    /// The point data ends inside a frame.
    #[error("frame {frame} is cut off by the end of the file")]
    Truncated {
        /// The first incomplete frame.
        frame: usize,
    },
    /// A coordinate is NaN or infinite though its residual says it is valid.
    #[error("frame {frame}, marker `{marker}`: a coordinate is not finite")]
    NotFinite {
        /// The frame.
        frame: usize,
        /// The marker.
        marker: String,
    },
    /// A dropout at the start or end has no sample on one side.
    #[error(
        "marker `{marker}` is missing from frame {first} to {last}, at the {} of the capture, \
         where it cannot be interpolated",
        if *.at_start { "start" } else { "end" }
    )]
    GapAtEdge {
        /// The marker.
        marker: String,
        /// First missing frame.
        first: usize,
        /// Last missing frame.
        last: usize,
        /// Whether the gap is at the start (else the end).
        at_start: bool,
    },
    /// A dropout too long to interpolate.
    #[error(
        "marker `{marker}` is missing from frame {first} to {last} ({:.1} ms, more than {:.0} ms)",
        1000.0 * seconds, 1000.0 * MAX_GAP_SECONDS
    )]
    GapTooLong {
        /// The marker.
        marker: String,
        /// First missing frame.
        first: usize,
        /// Last missing frame.
        last: usize,
        /// Duration of the gap.
        seconds: f64,
    },
}

/// The mean of some markers over a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    /// Times (frame / rate) and the mean's `x`, `y`, `z` in metres.
    pub recording: Recording,
    /// Every interpolated dropout, by marker then frame.
    pub gaps: Vec<Gap>,
    /// `POINT:RATE`, frames per second.
    pub rate: f64,
    /// `POINT:UNITS` as in the file (`mm` when absent).
    pub units: String,
}

/// The marker labels of a file (`POINT:LABELS`, then `LABELS2`, …), one per point.
pub fn labels(bytes: &[u8]) -> Result<Vec<String>, C3dError> {
    Ok(points::Layout::read(bytes)?.labels)
}

/// The mean position of `markers` in every frame of the file.
pub fn read_markers(bytes: &[u8], markers: &[String]) -> Result<Capture, C3dError> {
    let layout = points::Layout::read(bytes)?;
    if markers.is_empty() {
        return Err(C3dError::NoMarkersNamed(layout.labels));
    }
    let indices = markers
        .iter()
        .map(|m| {
            layout
                .labels
                .iter()
                .position(|l| l == m)
                .ok_or_else(|| C3dError::UnknownMarker {
                    marker: m.clone(),
                    available: layout.labels.clone(),
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut sum = vec![[0.0; 3]; layout.frames];
    let mut all_gaps = Vec::new();
    for (marker, &index) in markers.iter().zip(&indices) {
        let mut samples = layout.samples(index, marker)?;
        all_gaps.extend(gaps::fill(
            &mut samples,
            marker,
            layout.first_frame,
            layout.rate,
        )?);
        for (s, p) in sum.iter_mut().zip(samples) {
            let p = p.unwrap_or_default();
            for k in 0..3 {
                s[k] += p[k];
            }
        }
    }
    let n = markers.len() as f64;
    let scale = layout.metres_per_unit / n;
    let axis = |k: usize| sum.iter().map(|s| s[k] * scale).collect();
    Ok(Capture {
        recording: Recording {
            time: (0..layout.frames).map(|i| i as f64 / layout.rate).collect(),
            channels: ["x", "y", "z"]
                .iter()
                .enumerate()
                .map(|(k, name)| Series {
                    name: (*name).to_owned(),
                    values: axis(k),
                })
                .collect(),
        },
        gaps: all_gaps,
        rate: layout.rate,
        units: layout.units,
    })
}
