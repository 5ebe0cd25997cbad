//! Drawing helpers shared by the pictures: the PNG canvas, the embedded
//! font, colours, equal-aspect bounds and error mapping.
//!
//! Text is rendered by plotters' `ab_glyph` backend with DejaVu Sans from
//! the `dejavu` crate, so no system font or fontconfig is needed.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

use crate::ToolError;

/// The drawing area of a PNG being drawn.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// A chart with metric axes on a PNG.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The font family every text uses.
pub const FONT: &str = "sans-serif";
/// Pixels reserved for the axis labels below and left of a chart.
const X_LABEL_PX: u32 = 40;
const Y_LABEL_PX: u32 = 60;
/// Pixels of caption and margins above and around a chart.
const CAPTION_PX: u32 = 40;
const MARGIN_PX: u32 = 12;

/// Distinct line colours (segments, joints), reused cyclically.
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
];
/// Colour of contact markers.
pub const CONTACT: RGBColor = RGBColor(214, 39, 40);
/// Colour of the truth.
pub const TRUTH: RGBColor = RGBColor(0, 0, 0);

/// The `i`-th line colour.
pub fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Registers the embedded font with plotters (once per process).
fn register_font() -> Result<(), ToolError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ToolError::Failed(
            "the embedded font could not be loaded".into(),
        ))
    }
}

/// Draws a `size` PNG into `path` with `draw` and writes it out.
pub fn render_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), ToolError>,
) -> Result<(), ToolError> {
    register_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(drawing)?;
    draw(&root)?;
    root.present().map_err(|e| ToolError::File {
        path: path.to_owned(),
        detail: format!("cannot write the PNG: {e}"),
    })
}

/// A drawing error that is not about the output file.
pub fn drawing<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> ToolError {
    ToolError::Failed(format!("drawing failed: {e}"))
}

/// Data bounds of a chart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Bounds {
    /// The smallest bounds holding every point; `None` without points.
    pub fn around(points: impl IntoIterator<Item = (f64, f64)>) -> Option<Self> {
        points.into_iter().fold(None, |acc, (x, y)| {
            Some(match acc {
                None => Self {
                    x: (x, x),
                    y: (y, y),
                },
                Some(b) => Self {
                    x: (b.x.0.min(x), b.x.1.max(x)),
                    y: (b.y.0.min(y), b.y.1.max(y)),
                },
            })
        })
    }

    /// Grows each side by `fraction` of the span (at least `min_span` wide).
    pub fn padded(self, fraction: f64, min_span: f64) -> Self {
        self.padded_each(fraction, (min_span, min_span))
    }

    /// [`Bounds::padded`] with its own smallest span per axis.
    pub fn padded_each(self, fraction: f64, (min_x, min_y): (f64, f64)) -> Self {
        let pad = |(lo, hi): (f64, f64), min_span: f64| {
            let span = (hi - lo).max(min_span);
            let mid = 0.5 * (lo + hi);
            let half = 0.5 * span * (1.0 + 2.0 * fraction);
            (mid - half, mid + half)
        };
        Self {
            x: pad(self.x, min_x),
            y: pad(self.y, min_y),
        }
    }

    /// Widens one axis so one data unit is as long on both axes of a chart
    /// filling `area` (the picture is not distorted).
    pub fn equal_aspect(self, area: &Area<'_>) -> Self {
        let (w, h) = area.dim_in_pixel();
        let plot_w = f64::from(w.saturating_sub(Y_LABEL_PX + 2 * MARGIN_PX).max(1));
        let plot_h = f64::from(
            h.saturating_sub(X_LABEL_PX + CAPTION_PX + 2 * MARGIN_PX)
                .max(1),
        );
        let (dx, dy) = (self.x.1 - self.x.0, self.y.1 - self.y.0);
        let widen = |(lo, hi): (f64, f64), span: f64| {
            let mid = 0.5 * (lo + hi);
            (mid - 0.5 * span, mid + 0.5 * span)
        };
        if dx / plot_w > dy / plot_h {
            Self {
                x: self.x,
                y: widen(self.y, dx / plot_w * plot_h),
            }
        } else {
            Self {
                x: widen(self.x, dy / plot_h * plot_w),
                y: self.y,
            }
        }
    }
}

/// A captioned chart over `bounds` with a labelled mesh.
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    bounds: Bounds,
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, 'b>, ToolError> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(bounds.x.0..bounds.x.1, bounds.y.0..bounds.y.1)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 13))
        .draw()
        .map_err(drawing)?;
    Ok(chart)
}

/// Draws the legend of every labelled series.
/// Rings each of `points` in the contact colour (radius `radius` px), with
/// one "contact" legend entry; draws nothing for no points.
pub fn draw_contact_rings(
    chart: &mut Chart<'_, '_>,
    points: Vec<(f64, f64)>,
    radius: i32,
) -> Result<(), ToolError> {
    if points.is_empty() {
        return Ok(());
    }
    chart
        .draw_series(
            points
                .into_iter()
                .map(|p| Circle::new(p, radius, CONTACT.stroke_width(2))),
        )
        .map_err(drawing)?
        .label("contact")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, CONTACT.stroke_width(2)));
    Ok(())
}

pub fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<(), ToolError> {
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(drawing)
}

/// A dashed polyline (the truth's style).
pub fn dashed(
    points: Vec<(f64, f64)>,
    style: ShapeStyle,
) -> DashedLineSeries<std::vec::IntoIter<(f64, f64)>, i32> {
    DashedLineSeries::new(points, DASH_PX.0, DASH_PX.1, style)
}

/// Dash and gap lengths of [`dashed`] lines [px].
const DASH_PX: (i32, i32) = (8, 5);

/// A short legend sample of a [`dashed`] line: two dashes and the gap
/// between them.
pub fn legend_dashes(colour: RGBColor, width: u32) -> impl Fn((i32, i32)) -> DashSample {
    move |(x, y)| {
        let (dash, gap) = DASH_PX;
        DashSample {
            ends: [
                (x, y),
                (x + dash, y),
                (x + dash + gap, y),
                (x + 2 * dash + gap, y),
            ],
            style: colour.stroke_width(width),
        }
    }
}

/// Two dashes, each from one point of `ends` to the next.
pub struct DashSample {
    ends: [(i32, i32); 4],
    style: ShapeStyle,
}

impl<'a> PointCollection<'a, (i32, i32)> for &'a DashSample {
    type Point = &'a (i32, i32);
    type IntoIter = &'a [(i32, i32)];

    fn point_iter(self) -> Self::IntoIter {
        &self.ends
    }
}

impl<DB: DrawingBackend> Drawable<DB> for DashSample {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let points: Vec<BackendCoord> = points.collect();
        for dash in points.chunks_exact(2) {
            backend.draw_line(dash[0], dash[1], &self.style)?;
        }
        Ok(())
    }
}

/// A short legend sample line.
pub fn legend_line(colour: RGBColor, width: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(width))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dashed_legend_sample_has_a_gap_like_the_dashed_line() {
        let (w, h) = (40u32, 10u32);
        let mut pixels = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            root.draw(&legend_dashes(RED, 1)((5, 5))).unwrap();
            root.present().unwrap();
        }
        let at = |x: u32| {
            let i = ((5 * w + x) * 3) as usize;
            [pixels[i], pixels[i + 1], pixels[i + 2]]
        };
        let (dash, gap) = (DASH_PX.0 as u32, DASH_PX.1 as u32);
        assert_eq!(at(5 + dash / 2), [255, 0, 0], "first dash");
        assert_eq!(at(5 + dash + gap / 2), [255, 255, 255], "the gap");
        assert_eq!(at(5 + dash + gap + dash / 2), [255, 0, 0], "second dash");
    }

    #[test]
    fn bounds_hold_every_point_and_pad_degenerate_spans() {
        let b = Bounds::around([(0.0, 1.0), (2.0, -1.0), (1.0, 0.0)]).unwrap();
        assert_eq!(
            b,
            Bounds {
                x: (0.0, 2.0),
                y: (-1.0, 1.0)
            }
        );
        let p = Bounds::around([(1.0, 1.0)]).unwrap().padded(0.0, 2.0);
        assert_eq!(
            p,
            Bounds {
                x: (0.0, 2.0),
                y: (0.0, 2.0)
            }
        );
        assert!(Bounds::around(std::iter::empty()).is_none());
    }
}
