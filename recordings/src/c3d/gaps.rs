//! Marker dropouts: found, checked against the longest allowed gap, and
//! filled by linear interpolation between the samples on either side.

use super::{C3dError, MAX_GAP_SECONDS};

/// One interpolated dropout of a marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    /// The marker.
    pub marker: String,
    /// The file's number of the first missing frame.
    pub first_frame: usize,
    /// Missing frames.
    pub frames: usize,
    /// Their duration, frames / rate, in seconds.
    pub seconds: f64,
}

/// Fills every `None` of `samples`; `first_frame` is the file's number of
/// sample 0. After `Ok`, every sample is `Some`.
pub fn fill(
    samples: &mut [Option<[f64; 3]>],
    marker: &str,
    first_frame: usize,
    rate: f64,
) -> Result<Vec<Gap>, C3dError> {
    let mut gaps = Vec::new();
    let mut i = 0;
    while i < samples.len() {
        if samples[i].is_some() {
            i += 1;
            continue;
        }
        let start = i;
        while i < samples.len() && samples[i].is_none() {
            i += 1;
        }
        let (first, last) = (first_frame + start, first_frame + i - 1);
        let before = start.checked_sub(1).and_then(|b| samples[b]);
        let after = samples.get(i).copied().flatten();
        let (Some(a), Some(b)) = (before, after) else {
            return Err(C3dError::GapAtEdge {
                marker: marker.to_owned(),
                first,
                last,
                at_start: before.is_none(),
            });
        };
        let frames = i - start;
        let seconds = frames as f64 / rate;
        // A relative margin so that exactly 50 ms at, e.g., 100 Hz passes
        // despite the rounding of 5 / 100.
        if seconds > MAX_GAP_SECONDS * (1.0 + 1e-9) {
            return Err(C3dError::GapTooLong {
                marker: marker.to_owned(),
                first,
                last,
                seconds,
            });
        }
        let span = (frames + 1) as f64;
        for (k, s) in samples[start..i].iter_mut().enumerate() {
            let w = (k + 1) as f64 / span;
            *s = Some([0, 1, 2].map(|d| a[d] + w * (b[d] - a[d])));
        }
        gaps.push(Gap {
            marker: marker.to_owned(),
            first_frame: first,
            frames,
            seconds,
        });
    }
    Ok(gaps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64) -> Option<[f64; 3]> {
        Some([x, 2.0 * x, -x])
    }

    #[test]
    fn a_short_gap_is_interpolated_and_reported() {
        let mut s = vec![p(0.0), p(1.0), None, None, None, p(5.0)];
        let gaps = fill(&mut s, "m", 10, 100.0).unwrap();
        assert_eq!(s, vec![p(0.0), p(1.0), p(2.0), p(3.0), p(4.0), p(5.0)]);
        assert_eq!(
            gaps,
            vec![Gap {
                marker: "m".into(),
                first_frame: 12,
                frames: 3,
                seconds: 0.03
            }]
        );
    }

    #[test]
    fn fifty_ms_passes_and_more_fails() {
        let mut s = vec![p(0.0); 12];
        s[1..6].fill(None);
        assert_eq!(fill(&mut s, "m", 1, 100.0).unwrap()[0].frames, 5);
        let mut s = vec![p(0.0); 12];
        s[1..7].fill(None);
        let err = fill(&mut s, "m", 1, 100.0).unwrap_err();
        assert!(
            matches!(
                err,
                C3dError::GapTooLong {
                    first: 2,
                    last: 7,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("60.0 ms"), "{err}");
    }

    #[test]
    fn gaps_at_the_edges_are_errors() {
        let mut s = vec![None, p(1.0), p(2.0)];
        let err = fill(&mut s, "m", 1, 100.0).unwrap_err();
        assert!(matches!(
            err,
            C3dError::GapAtEdge {
                first: 1,
                last: 1,
                at_start: true,
                ..
            }
        ));
        let mut s = vec![p(1.0), None];
        let err = fill(&mut s, "m", 1, 100.0).unwrap_err();
        assert!(matches!(
            err,
            C3dError::GapAtEdge {
                at_start: false,
                ..
            }
        ));
    }
}
