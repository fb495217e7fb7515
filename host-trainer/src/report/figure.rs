//! What every figure shares: the error type, drawing to SVG or PNG by the
//! file's extension, the embedded font, the colours, a chart on two
//! [`Axis`]es, and a legend drawn *outside* the data.
//!
//! Plotters does not clip what is drawn outside a chart's ranges, so the
//! figures choose ranges that contain their lines and clamp bands into them
//! ([`Axis::clamped`]).

use std::path::Path;

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Axis;

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The file name ends in neither `.svg` nor `.png`.
    #[error("plot file `{0}` must end in .svg or .png")]
    UnknownFormat(String),
    /// The trace lacks a column the plot needs.
    #[error("the rollout has no column `{0}`")]
    MissingColumn(String),
    /// There is nothing to draw (no rollout, no learning curve).
    #[error("nothing to draw in {0}")]
    Empty(String),
    /// Drawing or writing failed.
    #[error("cannot draw {path}")]
    Draw {
        /// The file.
        path: String,
        /// What went wrong, as the drawing backend said.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// The cup, in every figure.
pub const CUP: RGBColor = RGBColor(31, 119, 180);
/// The ball, in every figure.
pub const BALL: RGBColor = RGBColor(214, 39, 40);
/// A third signal (torque, reward).
pub const OTHER: RGBColor = RGBColor(44, 160, 44);
/// Reference lines (optimum, hand-tuned baseline, limits).
pub const REFERENCE: RGBColor = RGBColor(60, 60, 60);

/// Tick labels.
pub const TICK_FONT: (&str, u32) = ("sans-serif", 15);
/// Axis descriptions and legend entries.
pub const LABEL_FONT: (&str, u32) = ("sans-serif", 16);
/// Panel captions.
pub const CAPTION_FONT: (&str, u32) = ("sans-serif", 18);
/// Figure titles.
pub const TITLE_FONT: (&str, u32) = ("sans-serif", 21);

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// What stopped a drawing, before it is tied to a file.
#[derive(Debug)]
pub enum Failure {
    /// A trace column is missing.
    MissingColumn(String),
    /// No data.
    Empty,
    /// The backend failed.
    Backend(Box<dyn std::error::Error + Send + Sync>),
}

impl<E: std::error::Error + Send + Sync + 'static> From<DrawingAreaErrorKind<E>> for Failure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self::Backend(Box::new(e))
    }
}

/// A drawing's result.
pub type DrawResult = Result<(), Failure>;

/// Something that can be drawn on any plotters backend.
pub trait Figure {
    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult;
}

/// Draws `figure` to `path`, SVG or PNG by the extension.
pub fn render(path: &Path, size: (u32, u32), figure: &impl Figure) -> Result<(), PlotError> {
    register_font();
    let name = path.display().to_string();
    let failed = |f: Failure| match f {
        Failure::MissingColumn(c) => PlotError::MissingColumn(c),
        Failure::Empty => PlotError::Empty(name.clone()),
        Failure::Backend(source) => PlotError::Draw {
            path: name.clone(),
            source,
        },
    };
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure.draw(&root).map_err(failed)?;
            root.present().map_err(|e| failed(e.into()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            figure.draw(&root).map_err(failed)?;
            root.present().map_err(|e| failed(e.into()))
        }
        _ => Err(PlotError::UnknownFormat(name)),
    }
}

/// One [`Axis`] as plotters sees it: a linear range in axis units whose
/// grid lines are the axis's ticks. (Plotters' own key-point wrapper keeps
/// the `f64` range's "no default formatting" marker, which its mesh then
/// refuses; the labels come from [`Axis::label`] anyway.)
#[derive(Debug, Clone)]
pub struct AxisCoord {
    range: Range<f64>,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl AxisCoord {
    fn of(axis: &Axis) -> Self {
        Self {
            range: axis.range(),
            bold: axis.ticks().to_vec(),
            light: axis.light().to_vec(),
        }
    }
}

impl Ranged for AxisCoord {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range.clone()).map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.range.clone()
    }
}

/// The coordinates of a chart on two [`Axis`]es (in axis units).
pub type Coords = Cartesian2d<AxisCoord, AxisCoord>;

/// How a chart's axes are described.
#[derive(Debug, Clone, Copy)]
pub struct Descriptions<'a> {
    /// Below the x axis; `None` hides the x tick labels too (a panel with
    /// another one under it on the same x axis).
    pub x: Option<&'a str>,
    /// Beside the y axis.
    pub y: &'a str,
    /// Width of the y tick labels' area, px.
    pub y_area: u32,
}

/// A chart on `area` over `x` and `y`, its mesh drawn with our ticks and labels.
pub fn chart<'a, DB: DrawingBackend<ErrorType: 'static>>(
    area: &'a DrawingArea<DB, Shift>,
    x: &Axis,
    y: &Axis,
    text: Descriptions<'_>,
) -> Result<ChartContext<'a, DB, Coords>, Failure> {
    let (xs, ys) = (AxisCoord::of(x), AxisCoord::of(y));
    // Room right and above for the last tick labels, which centre on the ends.
    let mut chart = ChartBuilder::on(area)
        .margin_top(10)
        .margin_right(28)
        .margin_left(6)
        .margin_bottom(4)
        .x_label_area_size(if text.x.is_some() { 52 } else { 10 })
        .y_label_area_size(text.y_area)
        .build_cartesian_2d(xs, ys)?;
    let x_label = |u: &f64| x.label(*u);
    let hidden = |_: &f64| String::new();
    let y_label = |u: &f64| y.label(*u);
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(if text.x.is_some() { &x_label } else { &hidden })
        .y_label_formatter(&y_label)
        .y_desc(text.y)
        .label_style(TICK_FONT)
        .axis_desc_style(LABEL_FONT)
        .bold_line_style(BLACK.mix(0.18))
        .light_line_style(BLACK.mix(0.06));
    if let Some(desc) = text.x {
        mesh.x_desc(desc);
    }
    mesh.draw()?;
    Ok(chart)
}

/// How a legend entry's sample is drawn.
#[derive(Debug, Clone, Copy)]
pub enum Sample {
    /// A line of this colour and width.
    Line(RGBColor, u32),
    /// A dashed line.
    Dashed(RGBColor, u32),
    /// A translucent band (mean ± std).
    Band(RGBColor),
    /// A filled dot.
    Dot(RGBColor),
    /// No sample: a note in grey.
    Note,
}

/// One legend entry.
#[derive(Debug, Clone)]
pub struct Entry {
    /// Its sample.
    pub sample: Sample,
    /// Its text.
    pub text: String,
}

impl Entry {
    /// An entry.
    pub fn new(sample: Sample, text: impl Into<String>) -> Self {
        Self {
            sample,
            text: text.into(),
        }
    }
}

/// Draws `entry`'s sample at `(x, y)` (left end, vertical centre), 26 px wide.
fn sample<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    entry: &Entry,
    (x, y): (i32, i32),
) -> DrawResult {
    match entry.sample {
        Sample::Line(color, width) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 26, y)],
                color.stroke_width(width),
            ))?;
        }
        Sample::Dashed(color, width) => {
            for start in [x, x + 10, x + 20] {
                area.draw(&PathElement::new(
                    vec![(start, y), (start + 6, y)],
                    color.stroke_width(width),
                ))?;
            }
        }
        Sample::Band(color) => {
            area.draw(&Rectangle::new(
                [(x, y - 7), (x + 26, y + 7)],
                color.mix(0.2).filled(),
            ))?;
        }
        Sample::Dot(color) => {
            area.draw(&Circle::new((x + 13, y), 5, color.filled()))?;
        }
        Sample::Note => {}
    }
    Ok(())
}

/// Draws `entries` one under the other from the top of `area`.
pub fn legend_column<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> DrawResult {
    let mut y = 24;
    for entry in entries {
        let text_x = if matches!(entry.sample, Sample::Note) {
            8
        } else {
            sample(area, entry, (8, y))?;
            42
        };
        let grey = BLACK.mix(0.6);
        let style = if matches!(entry.sample, Sample::Note) {
            TextStyle::from(LABEL_FONT.into_font()).color(&grey)
        } else {
            TextStyle::from(LABEL_FONT.into_font())
        };
        area.draw(&Text::new(
            entry.text.clone(),
            (text_x, y),
            style.pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        ))?;
        y += 26;
    }
    Ok(())
}

/// Draws `entries` side by side, centred in `area` (one line).
pub fn legend_row<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> DrawResult {
    let font = TextStyle::from(LABEL_FONT.into_font());
    let widths: Vec<i32> = entries
        .iter()
        .map(|e| {
            let text = area
                .estimate_text_size(&e.text, &font)
                .map_or(8 * e.text.len() as u32, |s| s.0);
            let sample = if matches!(e.sample, Sample::Note) {
                0
            } else {
                34
            };
            text as i32 + sample + 28
        })
        .collect();
    let (w, h) = area.dim_in_pixel();
    let mut x = (w as i32 - widths.iter().sum::<i32>()).max(0) / 2;
    let y = h as i32 / 2;
    for (entry, width) in entries.iter().zip(&widths) {
        let text_x = if matches!(entry.sample, Sample::Note) {
            x
        } else {
            sample(area, entry, (x, y))?;
            x + 34
        };
        area.draw(&Text::new(
            entry.text.clone(),
            (text_x, y),
            font.pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        ))?;
        x += width;
    }
    Ok(())
}

/// Fills `root` white and draws `title` across its top; the rest of it.
pub fn titled<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, Failure> {
    root.fill(&WHITE)?;
    Ok(root.titled(title, TITLE_FONT)?)
}
