//! The demonstration file: CSV with a header row.
//!
//! ```text
//! # comment lines start with '#'; blank lines are skipped
//! t,shoulder,elbow,ext_ball_x
//! 0.000,0.10,0.00,0.40
//! 0.002,0.11,0.01,0.41
//! ```
//!
//! - The first column is `t`, in seconds, strictly increasing, at any rate
//!   (not necessarily uniform).
//! - Then one column per degree of freedom, named by the user.
//! - Columns whose names start with `ext_` are external variables (e.g. the
//!   ball position relative to the cup), used for perceptual coupling.
//! - Optionally `<name>.vel` and `<name>.acc` give a column's velocity and
//!   acceleration; without them the trainer estimates derivatives from the
//!   positions. They may appear anywhere after `t`.
//! - Every cell must be a finite number; there must be at least
//!   [`MIN_SAMPLES`] rows.
//!
//! Every problem is reported with its 1-based line number and, where there is
//! one, the column's number and name.

use std::fmt::Write as _;

/// Fewest samples a demonstration may have.
pub const MIN_SAMPLES: usize = 5;

/// One named signal: a degree of freedom or an external variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Column name as in the file.
    pub name: String,
    /// Positions, one per sample.
    pub position: Vec<f64>,
    /// Velocities, if the file has them.
    pub velocity: Option<Vec<f64>>,
    /// Accelerations, if the file has them.
    pub acceleration: Option<Vec<f64>>,
}

impl Channel {
    /// A channel of positions only.
    pub fn new(name: impl Into<String>, position: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            position,
            velocity: None,
            acceleration: None,
        }
    }
}

/// A demonstration: sample times, degrees of freedom and external variables.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Sample times in seconds, strictly increasing.
    pub time: Vec<f64>,
    /// Degrees of freedom, in file order.
    pub dofs: Vec<Channel>,
    /// External variables (`ext_` columns), in file order.
    pub ext: Vec<Channel>,
}

/// What is wrong with a demonstration file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DemoErrorKind {
    /// The file has no header row.
    #[error("the file has no header row")]
    MissingHeader,
    /// The header's first column is not `t`.
    #[error("the first column must be `t` (time in seconds), found `{0}`")]
    FirstColumnNotTime(String),
    /// The header names no degree of freedom.
    #[error("the header names no degree-of-freedom column")]
    NoDofColumns,
    /// A header cell is empty.
    #[error("empty column name")]
    EmptyColumnName,
    /// Two columns have the same name.
    #[error("duplicate column name `{0}`")]
    DuplicateColumn(String),
    /// A `.vel`/`.acc` column has no position column.
    #[error("derivative column `{0}` has no position column `{1}`")]
    OrphanDerivative(String, String),
    /// A row has the wrong number of cells.
    #[error("expected {expected} cells, found {found}")]
    WrongCellCount {
        /// Cells in the header.
        expected: usize,
        /// Cells in this row.
        found: usize,
    },
    /// A cell is not a number.
    #[error("not a number: `{0}`")]
    NotANumber(String),
    /// A cell is NaN or infinite.
    #[error("value `{0}` is not finite")]
    NotFinite(String),
    /// Time does not strictly increase.
    #[error("time {value} does not increase after {previous}")]
    TimeNotIncreasing {
        /// Time of the row before.
        previous: f64,
        /// Time of this row.
        value: f64,
    },
    /// A channel has another number of samples than `t`.
    #[error("{found} samples, but `t` has {expected}")]
    WrongLength {
        /// Samples of `t`.
        expected: usize,
        /// Samples of this channel.
        found: usize,
    },
    /// Too few rows.
    #[error("{found} samples; at least {min} are needed")]
    TooFewSamples {
        /// Rows found.
        found: usize,
        /// Rows needed.
        min: usize,
    },
}

/// A problem in a demonstration file, with where it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {kind}", self.location())]
pub struct DemoError {
    /// 1-based line number (0 when the problem is the whole file).
    pub line: usize,
    /// 1-based column number and its name, where the problem has one.
    pub column: Option<(usize, String)>,
    /// What is wrong.
    pub kind: DemoErrorKind,
}

impl DemoError {
    fn location(&self) -> String {
        match (&self.column, self.line) {
            (Some((c, name)), l) => format!("line {l}, column {c} (`{name}`)"),
            (None, 0) => "file".to_string(),
            (None, l) => format!("line {l}"),
        }
    }
}

/// Which column of the file feeds which part of the demonstration.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    Time,
    Position { ext: bool, index: usize },
    Velocity { ext: bool, index: usize },
    Acceleration { ext: bool, index: usize },
}

/// How to write a demonstration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteOptions {
    /// Write `<name>.vel` and `<name>.acc` columns where the channel has them.
    pub derivatives: bool,
    /// Print values as the shortest decimal that reads back as the same `f32`
    /// (for data that came from the `f32` core); otherwise as `f64`.
    pub single_precision: bool,
}

impl Demonstration {
    /// Parses a demonstration file's text.
    pub fn parse_csv(text: &str) -> Result<Self, DemoError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (header_line, header) = lines.next().ok_or(DemoError {
            line: 0,
            column: None,
            kind: DemoErrorKind::MissingHeader,
        })?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let header_error = |column: usize, kind| DemoError {
            line: header_line,
            column: Some((column + 1, names.get(column).unwrap_or(&"").to_string())),
            kind,
        };
        if names.first() != Some(&"t") {
            let first = names.first().unwrap_or(&"").to_string();
            // A header that is all numbers is data without a header.
            let kind = if names.iter().all(|n| n.parse::<f64>().is_ok()) {
                DemoErrorKind::MissingHeader
            } else {
                DemoErrorKind::FirstColumnNotTime(first)
            };
            return Err(DemoError {
                line: header_line,
                column: None,
                kind,
            });
        }
        let mut demo = Demonstration {
            time: Vec::new(),
            dofs: Vec::new(),
            ext: Vec::new(),
        };
        for (c, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(header_error(c, DemoErrorKind::EmptyColumnName));
            }
            if names[..c].contains(name) {
                return Err(header_error(
                    c,
                    DemoErrorKind::DuplicateColumn(name.to_string()),
                ));
            }
        }
        let mut slots = vec![Slot::Time];
        for name in names.iter().skip(1) {
            if name.ends_with(".vel") || name.ends_with(".acc") {
                continue;
            }
            let ext = name.starts_with("ext_");
            let list = if ext { &mut demo.ext } else { &mut demo.dofs };
            list.push(Channel::new(*name, Vec::new()));
        }
        for (c, name) in names.iter().enumerate().skip(1) {
            let (base, derivative) = match name.rsplit_once('.') {
                Some((base, "vel")) => (base, Some(false)),
                Some((base, "acc")) => (base, Some(true)),
                _ => (*name, None),
            };
            let ext = base.starts_with("ext_");
            let list = if ext { &mut demo.ext } else { &mut demo.dofs };
            let index = list.iter().position(|ch| ch.name == base).ok_or_else(|| {
                header_error(
                    c,
                    DemoErrorKind::OrphanDerivative(name.to_string(), base.to_string()),
                )
            })?;
            slots.push(match derivative {
                None => Slot::Position { ext, index },
                Some(false) => {
                    list[index].velocity = Some(Vec::new());
                    Slot::Velocity { ext, index }
                }
                Some(true) => {
                    list[index].acceleration = Some(Vec::new());
                    Slot::Acceleration { ext, index }
                }
            });
        }
        if demo.dofs.is_empty() {
            return Err(DemoError {
                line: header_line,
                column: None,
                kind: DemoErrorKind::NoDofColumns,
            });
        }

        for (line, row) in lines {
            let cells: Vec<&str> = row.split(',').map(str::trim).collect();
            if cells.len() != names.len() {
                return Err(DemoError {
                    line,
                    column: None,
                    kind: DemoErrorKind::WrongCellCount {
                        expected: names.len(),
                        found: cells.len(),
                    },
                });
            }
            for (c, (cell, slot)) in cells.iter().zip(&slots).enumerate() {
                let error = |kind| DemoError {
                    line,
                    column: Some((c + 1, names[c].to_string())),
                    kind,
                };
                let value: f64 = cell
                    .parse()
                    .map_err(|_| error(DemoErrorKind::NotANumber(cell.to_string())))?;
                if !value.is_finite() {
                    return Err(error(DemoErrorKind::NotFinite(cell.to_string())));
                }
                match *slot {
                    Slot::Time => {
                        if let Some(&previous) = demo.time.last() {
                            if value <= previous {
                                return Err(error(DemoErrorKind::TimeNotIncreasing {
                                    previous,
                                    value,
                                }));
                            }
                        }
                        demo.time.push(value);
                    }
                    Slot::Position { ext, index } => {
                        demo.channel_mut(ext, index).position.push(value)
                    }
                    Slot::Velocity { ext, index } => {
                        if let Some(v) = demo.channel_mut(ext, index).velocity.as_mut() {
                            v.push(value);
                        }
                    }
                    Slot::Acceleration { ext, index } => {
                        if let Some(v) = demo.channel_mut(ext, index).acceleration.as_mut() {
                            v.push(value);
                        }
                    }
                }
            }
        }
        if demo.time.len() < MIN_SAMPLES {
            return Err(DemoError {
                line: 0,
                column: None,
                kind: DemoErrorKind::TooFewSamples {
                    found: demo.time.len(),
                    min: MIN_SAMPLES,
                },
            });
        }
        Ok(demo)
    }

    /// A demonstration from arrays, checked as [`Demonstration::parse_csv`]
    /// checks a file: at least one dof, non-empty unique names, every value
    /// finite, time strictly increasing, every series as long as `time`, at
    /// least [`MIN_SAMPLES`] samples. In an error, `line` is the 1-based
    /// sample (0 for the whole demonstration) and `column` the 1-based
    /// channel counting `t` first, then the dofs, then the external variables.
    pub fn new(time: Vec<f64>, dofs: Vec<Channel>, ext: Vec<Channel>) -> Result<Self, DemoError> {
        let demo = Self { time, dofs, ext };
        demo.check()?;
        Ok(demo)
    }

    fn check(&self) -> Result<(), DemoError> {
        let whole = |kind| DemoError {
            line: 0,
            column: None,
            kind,
        };
        if self.dofs.is_empty() {
            return Err(whole(DemoErrorKind::NoDofColumns));
        }
        let at = |line: usize, column: usize, name: &str, kind| DemoError {
            line,
            column: Some((column, name.to_string())),
            kind,
        };
        for (i, &t) in self.time.iter().enumerate() {
            if !t.is_finite() {
                return Err(at(i + 1, 1, "t", DemoErrorKind::NotFinite(t.to_string())));
            }
            if let Some(&previous) = i.checked_sub(1).and_then(|p| self.time.get(p)) {
                if t <= previous {
                    let kind = DemoErrorKind::TimeNotIncreasing { previous, value: t };
                    return Err(at(i + 1, 1, "t", kind));
                }
            }
        }
        let channels = self.dofs.iter().chain(&self.ext);
        for (c, channel) in channels.clone().enumerate() {
            let (column, name) = (c + 2, channel.name.as_str());
            if name.is_empty() {
                return Err(at(0, column, name, DemoErrorKind::EmptyColumnName));
            }
            if name == "t" || channels.clone().take(c).any(|o| o.name == name) {
                let kind = DemoErrorKind::DuplicateColumn(name.to_string());
                return Err(at(0, column, name, kind));
            }
            let series = [
                Some(&channel.position),
                channel.velocity.as_ref(),
                channel.acceleration.as_ref(),
            ];
            for values in series.into_iter().flatten() {
                if values.len() != self.time.len() {
                    let kind = DemoErrorKind::WrongLength {
                        expected: self.time.len(),
                        found: values.len(),
                    };
                    return Err(at(0, column, name, kind));
                }
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    let kind = DemoErrorKind::NotFinite(values[i].to_string());
                    return Err(at(i + 1, column, name, kind));
                }
            }
        }
        if self.time.len() < MIN_SAMPLES {
            return Err(whole(DemoErrorKind::TooFewSamples {
                found: self.time.len(),
                min: MIN_SAMPLES,
            }));
        }
        Ok(())
    }

    fn channel_mut(&mut self, ext: bool, index: usize) -> &mut Channel {
        let list = if ext { &mut self.ext } else { &mut self.dofs };
        &mut list[index]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Duration from the first to the last sample, in seconds.
    pub fn duration(&self) -> f64 {
        match (self.time.first(), self.time.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The demonstration as CSV text.
    pub fn to_csv(&self, options: WriteOptions) -> String {
        let channels: Vec<&Channel> = self.dofs.iter().chain(&self.ext).collect();
        let mut out = String::from("t");
        let mut columns: Vec<&[f64]> = vec![&self.time];
        for ch in &channels {
            out.push(',');
            out.push_str(&ch.name);
            columns.push(&ch.position);
            if options.derivatives {
                for (suffix, values) in [(".vel", &ch.velocity), (".acc", &ch.acceleration)] {
                    if let Some(v) = values {
                        let _ = write!(out, ",{}{suffix}", ch.name);
                        columns.push(v);
                    }
                }
            }
        }
        out.push('\n');
        for i in 0..self.time.len() {
            for (c, column) in columns.iter().enumerate() {
                if c > 0 {
                    out.push(',');
                }
                let v = column.get(i).copied().unwrap_or(f64::NAN);
                let _ = if options.single_precision {
                    write!(out, "{}", v as f32)
                } else {
                    write!(out, "{v}")
                };
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn arrays_are_checked_like_a_file() {
        let time = vec![0.0, 0.1, 0.2, 0.3, 0.4];
        let q = |v: Vec<f64>| vec![Channel::new("q", v)];
        let ok = Demonstration::new(time.clone(), q(vec![0.0; 5]), Vec::new());
        assert_eq!(ok.map(|d| d.len()), Ok(5));
        let kind = |r: Result<Demonstration, DemoError>| r.map_err(|e| e.kind).err();
        assert_eq!(
            kind(Demonstration::new(
                time.clone(),
                q(vec![0.0; 4]),
                Vec::new()
            )),
            Some(DemoErrorKind::WrongLength {
                expected: 5,
                found: 4
            })
        );
        let mut nan = vec![0.0; 5];
        nan[2] = f64::NAN;
        let e = Demonstration::new(time.clone(), q(nan), Vec::new()).err();
        assert_eq!(e.as_ref().map(|e| e.line), Some(3));
        assert!(matches!(
            e.map(|e| e.kind),
            Some(DemoErrorKind::NotFinite(_))
        ));
        let backwards = vec![0.0, 0.1, 0.1, 0.3, 0.4];
        assert!(matches!(
            kind(Demonstration::new(backwards, q(vec![0.0; 5]), Vec::new())),
            Some(DemoErrorKind::TimeNotIncreasing { .. })
        ));
        let twice = vec![
            Channel::new("q", vec![0.0; 5]),
            Channel::new("q", vec![0.0; 5]),
        ];
        assert_eq!(
            kind(Demonstration::new(time.clone(), twice, Vec::new())),
            Some(DemoErrorKind::DuplicateColumn("q".into()))
        );
        assert_eq!(
            kind(Demonstration::new(
                time[..3].to_vec(),
                q(vec![0.0; 3]),
                Vec::new()
            )),
            Some(DemoErrorKind::TooFewSamples {
                found: 3,
                min: MIN_SAMPLES
            })
        );
        assert_eq!(
            kind(Demonstration::new(time, Vec::new(), Vec::new())),
            Some(DemoErrorKind::NoDofColumns)
        );
    }

    use super::*;

    fn err(text: &str) -> DemoError {
        Demonstration::parse_csv(text).unwrap_err()
    }

    const GOOD: &str = "# a comment\nt,a,b,ext_x\n0,0,1,5\n0.1,0.1,1,5\n\n0.25,0.2,1.5,6\n0.3,0.3,2,7\n0.5,0.4,2,7\n";

    #[test]
    fn parses_dofs_and_external_columns() {
        let d = Demonstration::parse_csv(GOOD).unwrap();
        assert_eq!(d.time, vec![0.0, 0.1, 0.25, 0.3, 0.5]);
        assert_eq!(d.dofs.len(), 2);
        assert_eq!(d.dofs[1].name, "b");
        assert_eq!(d.ext[0].name, "ext_x");
        assert_eq!(d.ext[0].position[3], 7.0);
        assert!((d.duration() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn derivative_columns_attach_to_their_channel() {
        let text = "t,a.vel,a,a.acc\n0,1,2,3\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n";
        let d = Demonstration::parse_csv(text).unwrap();
        assert_eq!(d.dofs.len(), 1);
        assert_eq!(d.dofs[0].velocity.as_deref(), Some(&[1.0; 5][..]));
        assert_eq!(d.dofs[0].acceleration.as_deref(), Some(&[3.0; 5][..]));
    }

    #[test]
    fn round_trip_through_text_is_exact() {
        let mut d = Demonstration::parse_csv(GOOD).unwrap();
        d.dofs[0].velocity = Some(vec![0.1, 1.0 / 3.0, -2.5e-9, 4.0, 5.0]);
        d.dofs[0].acceleration = Some(vec![1e300, 0.0, -0.0, 1.0, 2.0]);
        let opts = WriteOptions {
            derivatives: true,
            single_precision: false,
        };
        let back = Demonstration::parse_csv(&d.to_csv(opts)).unwrap();
        assert_eq!(back, d);
    }

    #[test]
    fn every_error_names_its_place() {
        let cases: Vec<(&str, DemoError)> = vec![
            (
                "",
                DemoError {
                    line: 0,
                    column: None,
                    kind: DemoErrorKind::MissingHeader,
                },
            ),
            (
                "# only\n\n",
                DemoError {
                    line: 0,
                    column: None,
                    kind: DemoErrorKind::MissingHeader,
                },
            ),
            (
                "0,1\n1,2\n",
                DemoError {
                    line: 1,
                    column: None,
                    kind: DemoErrorKind::MissingHeader,
                },
            ),
            (
                "time,a\n",
                DemoError {
                    line: 1,
                    column: None,
                    kind: DemoErrorKind::FirstColumnNotTime("time".into()),
                },
            ),
            (
                "t\n0\n",
                DemoError {
                    line: 1,
                    column: None,
                    kind: DemoErrorKind::NoDofColumns,
                },
            ),
            (
                "t,ext_a\n0,1\n",
                DemoError {
                    line: 1,
                    column: None,
                    kind: DemoErrorKind::NoDofColumns,
                },
            ),
            (
                "t,a,,b\n",
                DemoError {
                    line: 1,
                    column: Some((3, String::new())),
                    kind: DemoErrorKind::EmptyColumnName,
                },
            ),
            (
                "t,a,a\n",
                DemoError {
                    line: 1,
                    column: Some((3, "a".into())),
                    kind: DemoErrorKind::DuplicateColumn("a".into()),
                },
            ),
            (
                "t,a,b.vel\n",
                DemoError {
                    line: 1,
                    column: Some((3, "b.vel".into())),
                    kind: DemoErrorKind::OrphanDerivative("b.vel".into(), "b".into()),
                },
            ),
            (
                "t,a\n0,1\n1,2,3\n",
                DemoError {
                    line: 3,
                    column: None,
                    kind: DemoErrorKind::WrongCellCount {
                        expected: 2,
                        found: 3,
                    },
                },
            ),
            (
                "t,a\n0,1\n1,x\n",
                DemoError {
                    line: 3,
                    column: Some((2, "a".into())),
                    kind: DemoErrorKind::NotANumber("x".into()),
                },
            ),
            (
                "t,a\n0,1\n1,\n",
                DemoError {
                    line: 3,
                    column: Some((2, "a".into())),
                    kind: DemoErrorKind::NotANumber(String::new()),
                },
            ),
            (
                "t,a\n0,1\n1,NaN\n",
                DemoError {
                    line: 3,
                    column: Some((2, "a".into())),
                    kind: DemoErrorKind::NotFinite("NaN".into()),
                },
            ),
            (
                "t,a\n0,1\n1,inf\n",
                DemoError {
                    line: 3,
                    column: Some((2, "a".into())),
                    kind: DemoErrorKind::NotFinite("inf".into()),
                },
            ),
            (
                "t,a\n0,1\n# c\n0,2\n",
                DemoError {
                    line: 4,
                    column: Some((1, "t".into())),
                    kind: DemoErrorKind::TimeNotIncreasing {
                        previous: 0.0,
                        value: 0.0,
                    },
                },
            ),
            (
                "t,a\n0,1\n-1,2\n",
                DemoError {
                    line: 3,
                    column: Some((1, "t".into())),
                    kind: DemoErrorKind::TimeNotIncreasing {
                        previous: 0.0,
                        value: -1.0,
                    },
                },
            ),
            (
                "t,a\n0,1\n1,2\n",
                DemoError {
                    line: 0,
                    column: None,
                    kind: DemoErrorKind::TooFewSamples {
                        found: 2,
                        min: MIN_SAMPLES,
                    },
                },
            ),
        ];
        for (text, expected) in cases {
            assert_eq!(err(text), expected, "for {text:?}");
        }
        assert_eq!(
            err("t,a\n0,1\n1,x\n").to_string(),
            "line 3, column 2 (`a`): not a number: `x`"
        );
    }

    proptest::proptest! {
        #[test]
        fn parser_never_panics(text in "[t,a.velxc_0-9\\n#\\-eE+ NaIinf]{0,200}") {
            let _ = Demonstration::parse_csv(&text);
        }
    }
}
