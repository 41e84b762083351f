//! The figures of `hoapimit experiment`, drawn with plotters as PNG and SVG: forward-model
//! maps like the paper's Fig. 3, log-likelihood curves and bars like Fig. 4, Viterbi paths
//! like Fig. 5. Text uses the DejaVu Sans font embedded from `assets/fonts/`, so drawing
//! needs no system font library.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() -> Result<()> {
    let mut result = Ok(());
    REGISTER.call_once(|| {
        result = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| anyhow!("the embedded DejaVu Sans font is not a readable TrueType font"));
    });
    result
}

/// Hues of the series, in order (colour-blind safe: Okabe–Ito).
const HUES: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

fn hue(i: usize) -> RGBColor {
    HUES[i % HUES.len()]
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Pixel size of the PNG (and the SVG's view box).
    fn size(&self) -> (u32, u32);

    /// Draws the figure.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// The box's start (the origin every map and path is drawn from) as a cross, and the legend
/// in the upper right corner with labels of `font` px.
pub(crate) fn start_and_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    font: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(std::iter::once(Cross::new(
            (0.0, 0.0),
            7,
            BLACK.stroke_width(2),
        )))?
        .label("box start")
        .legend(|(x, y)| Cross::new((x + 7, y), 6, BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", font))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// The legend at `position` and, when there is one, a note along the bottom of a figure
/// `height` px tall.
fn legend_and_note<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    root: &DrawingArea<DB, Shift>,
    position: SeriesLabelPosition,
    note: &str,
    height: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(position)
        .draw()?;
    if !note.is_empty() {
        root.draw(&Text::new(
            note.to_owned(),
            (70, i32::try_from(height).unwrap_or(560) - 18),
            ("sans-serif", 13),
        ))?;
    }
    Ok(())
}

/// Writes `fig` as `dir/stem.png` and `dir/stem.svg`; returns both paths.
pub(crate) fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    register_font()?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    {
        let root = BitMapBackend::new(&png, fig.size()).into_drawing_area();
        fig.draw(&root)
            .with_context(|| format!("drawing {}", png.display()))?;
        root.present()
            .with_context(|| format!("writing {}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, fig.size()).into_drawing_area();
        fig.draw(&root)
            .with_context(|| format!("drawing {}", svg.display()))?;
        root.present()
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    Ok(vec![png, svg])
}

/// One action's normalised outcome histogram marginalised onto two axes (Eq. 4): square
/// cells of `cell_cm`.
#[derive(Debug, Clone)]
pub(crate) struct XyMap {
    /// Legend entry.
    pub(crate) label: String,
    /// (horizontal centre cm, vertical centre cm, probability), in page coordinates.
    pub(crate) cells: Vec<(f64, f64, f64)>,
}

/// Where the box ends up, one hue per map, intensity ∝ probability (Fig. 3). The box
/// starts at the origin.
#[derive(Debug, Clone)]
pub(crate) struct ForwardMapFigure {
    pub(crate) title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) cell_cm: f64,
    /// Label the horizontal axis with negated values (a top-down view has −Y to the right).
    pub(crate) negate_horizontal: bool,
    pub(crate) maps: Vec<XyMap>,
}

impl Figure for ForwardMapFigure {
    fn size(&self) -> (u32, u32) {
        (760, 680)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let half = 0.5 * self.cell_cm;
        let (mut x0, mut x1, mut y0, mut y1) = (-2.0f64, 2.0f64, -2.0f64, 2.0f64);
        for m in &self.maps {
            for &(x, y, _) in &m.cells {
                x0 = x0.min(x - half);
                x1 = x1.max(x + half);
                y0 = y0.min(y - half);
                y1 = y1.max(y + half);
            }
        }
        // Square cells: one span on both axes, padded by a cell.
        let span = (x1 - x0).max(y1 - y0) + 2.0 * self.cell_cm;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let sign = if self.negate_horizontal { -1.0 } else { 1.0 };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(
                (cx - 0.5 * span)..(cx + 0.5 * span),
                (cy - 0.5 * span)..(cy + 0.5 * span),
            )?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|v| format!("{:.0}", sign * v + 0.0))
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 15))
            .draw()?;
        for (i, m) in self.maps.iter().enumerate() {
            let top = m.cells.iter().map(|c| c.2).fold(0.0f64, f64::max);
            let base = hue(i);
            let cells = m.cells.iter().map(|&(x, y, p)| {
                let a = if top > 0.0 {
                    0.15 + 0.85 * p / top
                } else {
                    0.0
                };
                Rectangle::new(
                    [(x - half, y - half), (x + half, y + half)],
                    base.mix(a).filled(),
                )
            });
            chart
                .draw_series(cells)?
                .label(&m.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], base.filled()));
        }
        start_and_legend(&mut chart, 15)
    }
}

/// One curve over robot iterations; `marks` are (iteration, filled) points drawn on it.
#[derive(Debug, Clone)]
pub(crate) struct Curve {
    pub(crate) label: String,
    pub(crate) points: Vec<(f64, f64)>,
    pub(crate) marks: Vec<(f64, f64, bool)>,
}

/// Curves against the iteration number (Fig. 4a), with an optional vertical marker.
#[derive(Debug, Clone)]
pub(crate) struct CurvesFigure {
    pub(crate) title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) curves: Vec<Curve>,
    /// (x, label) of a dashed vertical line.
    pub(crate) marker: Option<(f64, String)>,
    pub(crate) note: String,
}

impl Figure for CurvesFigure {
    fn size(&self) -> (u32, u32) {
        (900, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let all = self.curves.iter().flat_map(|c| c.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in all {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 0.0);
        }
        let pad = 0.08 * (y1 - y0).max(0.5);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((x0 - 0.5)..(x1 + 0.5), (y0 - pad)..(y1 + pad))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 15))
            .draw()?;
        if let Some((x, label)) = &self.marker {
            let style = BLACK.mix(0.6).stroke_width(1);
            let dashes = (0..40).map(|k| {
                let a = y0 - pad + (y1 - y0 + 2.0 * pad) * f64::from(k) / 40.0;
                let b = a + 0.5 * (y1 - y0 + 2.0 * pad) / 40.0;
                PathElement::new(vec![(*x, a), (*x, b)], style)
            });
            chart.draw_series(dashes)?;
            chart.draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x + 0.3, y1 + 0.5 * pad),
                ("sans-serif", 14),
            )))?;
        }
        for (i, c) in self.curves.iter().enumerate() {
            let colour = hue(i);
            chart
                .draw_series(LineSeries::new(c.points.clone(), colour.stroke_width(2)))?
                .label(&c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            chart.draw_series(c.marks.iter().map(|&(x, y, filled)| {
                let style = if filled {
                    colour.filled()
                } else {
                    colour.stroke_width(2)
                };
                Circle::new((x, y), 4, style)
            }))?;
        }
        legend_and_note(
            &mut chart,
            root,
            SeriesLabelPosition::LowerLeft,
            &self.note,
            self.size().1,
        )
    }
}

/// One panel of Fig. 4b: per action, ln prior (black) and ln forward (grey).
#[derive(Debug, Clone)]
pub(crate) struct BarPanel {
    pub(crate) title: String,
    /// (action label, ln prior, ln forward).
    pub(crate) bars: Vec<(String, f64, f64)>,
}

/// Side-by-side bar panels (Fig. 4b).
#[derive(Debug, Clone)]
pub(crate) struct BarsFigure {
    pub(crate) title: String,
    pub(crate) panels: Vec<BarPanel>,
}

impl Figure for BarsFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, ("sans-serif", 22))?;
        let low = self
            .panels
            .iter()
            .flat_map(|p| p.bars.iter().flat_map(|b| [b.1, b.2]))
            .fold(0.0f64, f64::min);
        // Room below the longest bar for the legend.
        let low = (low * 1.4).min(-1.0);
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            let n = panel.bars.len().max(1);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..(n as f64), low..(-0.1 * low))?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("log likelihood")
                .label_style(("sans-serif", 14))
                .draw()?;
            // Action names above their pair of bars (which hang from zero).
            chart.draw_series(panel.bars.iter().enumerate().map(|(i, b)| {
                Text::new(
                    b.0.clone(),
                    (i as f64 + 0.1, -0.07 * low),
                    ("sans-serif", 13),
                )
            }))?;
            for (i, (_, prior, forward)) in panel.bars.iter().enumerate() {
                let x = i as f64;
                chart.draw_series([
                    Rectangle::new([(x + 0.12, *prior), (x + 0.48, 0.0)], BLACK.filled()),
                    Rectangle::new(
                        [(x + 0.52, *forward), (x + 0.88, 0.0)],
                        RGBColor(150, 150, 150).filled(),
                    ),
                ])?;
            }
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                .label("ln P(a | s_t, s_G)")
                .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], BLACK.filled()));
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                .label("ln P(s_t+1 | a, s_t)")
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 6), (x + 14, y + 6)],
                        RGBColor(150, 150, 150).filled(),
                    )
                });
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
        Ok(())
    }
}

/// One Viterbi path: the state (1-based) at each frame.
#[derive(Debug, Clone)]
pub(crate) struct StatePath {
    pub(crate) label: String,
    pub(crate) frame_dt: f64,
    pub(crate) states: Vec<usize>,
}

/// Viterbi state paths against time (Fig. 5).
#[derive(Debug, Clone)]
pub(crate) struct PathsFigure {
    pub(crate) title: String,
    pub(crate) n_states: usize,
    pub(crate) paths: Vec<StatePath>,
}

impl Figure for PathsFigure {
    fn size(&self) -> (u32, u32) {
        (900, 540)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let t_max = self
            .paths
            .iter()
            .map(|p| p.states.len() as f64 * p.frame_dt)
            .fold(0.5f64, f64::max);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_max * 1.02, 0.5..(self.n_states as f64 + 0.5))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("HMM state")
            .y_labels(self.n_states)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 15))
            .draw()?;
        let n = self.paths.len().max(1) as f64;
        for (i, p) in self.paths.iter().enumerate() {
            let colour = hue(i);
            // Offset the paths a little so that equal segments stay visible.
            let dy = 0.24 * (i as f64 - 0.5 * (n - 1.0)) / n;
            let mut pts = Vec::with_capacity(2 * p.states.len());
            for (k, &s) in p.states.iter().enumerate() {
                let y = s as f64 + dy;
                pts.push((k as f64 * p.frame_dt, y));
                pts.push(((k + 1) as f64 * p.frame_dt, y));
            }
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(&p.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_png(path: &Path) -> bool {
        std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 2000)
    }

    fn is_svg(path: &Path, needle: &str) -> bool {
        std::fs::read_to_string(path).is_ok_and(|s| s.contains("<svg") && s.contains(needle))
    }

    #[test]
    fn every_figure_kind_writes_a_png_and_an_svg_with_its_labels() {
        let dir = std::env::temp_dir().join(format!("hoapimit-plot-test-{}", std::process::id()));
        let map = ForwardMapFigure {
            title: "forward models".into(),
            x_label: "Y (cm)".into(),
            y_label: "X (cm)".into(),
            cell_cm: 1.0,
            negate_horizontal: true,
            maps: vec![XyMap {
                label: "action 0".into(),
                cells: vec![(3.0, 0.0, 0.7), (4.0, 1.0, 0.3)],
            }],
        };
        let curves = CurvesFigure {
            title: "log likelihood".into(),
            x_label: "iteration".into(),
            y_label: "ln".into(),
            curves: vec![Curve {
                label: "one hand".into(),
                points: vec![(1.0, -1.0), (2.0, -3.0)],
                marks: vec![(1.0, -1.0, false)],
            }],
            marker: Some((2.0, "switch".into())),
            note: "note".into(),
        };
        let bars = BarsFigure {
            title: "breakdown".into(),
            panels: vec![BarPanel {
                title: "iteration 1".into(),
                bars: vec![("a0".into(), -0.4, -0.1), ("a1".into(), -1.2, -0.2)],
            }],
        };
        let paths = PathsFigure {
            title: "viterbi".into(),
            n_states: 10,
            paths: vec![StatePath {
                label: "ana".into(),
                frame_dt: 1.0 / 120.0,
                states: (0..200).map(|k| 1 + k / 20).collect(),
            }],
        };
        for (stem, files, needle) in [
            ("map", save(&map, &dir, "map").unwrap(), "action 0"),
            ("curves", save(&curves, &dir, "curves").unwrap(), "one hand"),
            ("bars", save(&bars, &dir, "bars").unwrap(), "iteration 1"),
            ("paths", save(&paths, &dir, "paths").unwrap(), "ana"),
        ] {
            assert!(is_png(&files[0]), "{stem}: {}", files[0].display());
            assert!(is_svg(&files[1], needle), "{stem}: {}", files[1].display());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// One grid of success rates over box offsets: `rates[(dx mm, dy mm)]` in [0, 1] on the
/// square cells centred on `axis_cm` (both axes).
#[derive(Debug, Clone)]
pub(crate) struct HeatPanel {
    pub(crate) title: String,
    pub(crate) axis_cm: Vec<f64>,
    pub(crate) rates: std::collections::BTreeMap<(i64, i64), f64>,
}

/// Panels of success per cell in `columns` columns (the offsets experiment: blind beside
/// adapted), red (0 %) through yellow to green (100 %), each cell labelled with its rate.
/// Δy grows to the robot's left, drawn leftwards (a top view from behind the robot).
#[derive(Debug, Clone)]
pub(crate) struct HeatmapFigure {
    pub(crate) title: String,
    pub(crate) columns: usize,
    pub(crate) panels: Vec<HeatPanel>,
}

/// Red → yellow → green for 0 → 0.5 → 1.
fn rate_colour(r: f64) -> RGBColor {
    let r = r.clamp(0.0, 1.0);
    let (red, green) = if r < 0.5 {
        (220.0, 60.0 + 380.0 * r)
    } else {
        (220.0 - 360.0 * (r - 0.5), 250.0 - 60.0 * (r - 0.5))
    };
    RGBColor(red as u8, green as u8, 70)
}

impl Figure for HeatmapFigure {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.columns.max(1)) as u32;
        (420 * self.columns.max(1) as u32, 60 + 380 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(&self.title, ("sans-serif", 20))?;
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            let step = panel
                .axis_cm
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            let half = if step.is_finite() { 0.5 * step } else { 1.0 };
            let lo = panel.axis_cm.first().copied().unwrap_or(0.0) - half;
            let hi = panel.axis_cm.last().copied().unwrap_or(0.0) + half;
            // Horizontal: −Δy (the robot's left drawn on the left); vertical: Δx.
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d(-hi..-lo, lo..hi)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("Δy, cm (robot's left ←)")
                .y_desc("Δx, cm (away from the robot)")
                .x_label_formatter(&|v| format!("{:.1}", -v + 0.0))
                .y_label_formatter(&|v| format!("{v:.1}"))
                .label_style(("sans-serif", 13))
                .draw()?;
            for (&(dx, dy), &rate) in &panel.rates {
                let (x, y) = (-(dy as f64) / 10.0, dx as f64 / 10.0);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - half, y - half), (x + half, y + half)],
                    rate_colour(rate).filled(),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("{:.0}", 100.0 * rate),
                    (x - 0.45 * half, y + 0.2 * half),
                    ("sans-serif", 14),
                )))?;
            }
        }
        Ok(())
    }
}

/// One joint of a mimicry over time: the target the robot was asked to follow, the pose it was
/// sent, and shaded spans where the collision guard limited it.
#[derive(Debug, Clone)]
pub(crate) struct TrackFigure {
    pub(crate) title: String,
    pub(crate) y_label: String,
    /// (t s, target rad, sent rad) per followed frame.
    pub(crate) points: Vec<(f64, f64, f64)>,
    /// (from s, to s) spans the guard limited.
    pub(crate) limited: Vec<(f64, f64)>,
    pub(crate) note: String,
}

impl Figure for TrackFigure {
    fn size(&self) -> (u32, u32) {
        (960, 480)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(t, q, s) in &self.points {
            x0 = x0.min(t);
            x1 = x1.max(t);
            y0 = y0.min(q.min(s));
            y1 = y1.max(q.max(s));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
        }
        let pad = 0.08 * (y1 - y0).max(0.2);
        let (lo, hi) = (y0 - pad, y1 + pad);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 15))
            .draw()?;
        let shade = RGBColor(230, 159, 0).mix(0.25);
        chart
            .draw_series(
                self.limited
                    .iter()
                    .map(|&(a, b)| Rectangle::new([(a, lo), (b, hi)], shade.filled())),
            )?
            .label("collision-limited")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], shade.filled()));
        let series = [
            ("target (retargeted)", hue(0), 0usize),
            ("sent (limits + guard)", hue(1), 1usize),
        ];
        for (label, colour, k) in series {
            let pts = self
                .points
                .iter()
                .map(|&(t, q, s)| (t, if k == 0 { q } else { s }));
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        legend_and_note(
            &mut chart,
            root,
            SeriesLabelPosition::UpperRight,
            &self.note,
            self.size().1,
        )
    }
}
