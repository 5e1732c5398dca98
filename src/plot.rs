//! PNG line plots (plotters, bitmap backend). Text is drawn with DejaVu Sans embedded in the
//! binary (the `dejavu` crate), so a plot looks the same on a machine without system fonts.
//! Files are written atomically. Built without the `plot` feature, the plots are described but
//! not drawn: [`LinePlot::write_png`] writes nothing.

#[cfg(feature = "plot")]
use crate::output::write_atomic_with;
use anyhow::Result;
#[cfg(feature = "plot")]
use anyhow::anyhow;
#[cfg(feature = "plot")]
use plotters::prelude::*;
use std::path::Path;
#[cfg(feature = "plot")]
use std::sync::Once;

/// One named curve.
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Also mark each point (for sparse measured data).
    pub markers: bool,
}

/// A 2-D line plot.
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// Axis labels with units.
    pub x_label: String,
    /// Axis labels with units.
    pub y_label: String,
    /// Logarithmic axes.
    pub log_x: bool,
    /// Logarithmic axes.
    pub log_y: bool,
    /// The curves.
    pub curves: Vec<Curve>,
}

/// Make the embedded DejaVu Sans the `sans-serif` family (once per process).
#[cfg(feature = "plot")]
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Only fails on malformed font bytes, which the crate does not ship.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

#[cfg(feature = "plot")]
fn range(values: impl Iterator<Item = f64> + Clone, log: bool) -> (f64, f64) {
    let finite = values.filter(|v| v.is_finite() && (!log || *v > 0.0));
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (if log { 1e-3 } else { 0.0 }, 1.0);
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    }
}

#[cfg(feature = "plot")]
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

impl LinePlot {
    /// The same plot with `title`.
    pub fn titled(self, title: String) -> Self {
        LinePlot { title, ..self }
    }

    /// Draw into `path` (PNG, 900×600); nothing without the `plot` feature.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        #[cfg(feature = "plot")]
        {
            register_font();
            write_atomic_with(path, |tmp| self.draw(tmp).map_err(|e| anyhow!("plot: {e}")))
        }
        #[cfg(not(feature = "plot"))]
        {
            let _ = path;
            Ok(())
        }
    }

    #[cfg(feature = "plot")]
    fn draw(&self, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let xs = self
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.0));
        let ys = self
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1));
        let (x0, x1) = range(xs, self.log_x);
        let (y0, y1) = range(ys, self.log_y);
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(&self.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75);
        let fmt = |v: &f64| {
            if v.abs() >= 1e4 || (v.abs() < 1e-2 && *v != 0.0) {
                format!("{v:.0e}")
            } else {
                // Six decimals at most, trailing zeros dropped (0.30000000000000004 → 0.3).
                let s = format!("{v:.6}");
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            }
        };
        macro_rules! finish {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(&self.x_label)
                    .y_desc(&self.y_label)
                    .x_label_formatter(&fmt)
                    .y_label_formatter(&fmt)
                    .draw()?;
                for (i, c) in self.curves.iter().enumerate() {
                    let color = COLORS[i % COLORS.len()];
                    let pts: Vec<(f64, f64)> = c
                        .points
                        .iter()
                        .copied()
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .filter(|p| (!self.log_x || p.0 > 0.0) && (!self.log_y || p.1 > 0.0))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
                        .label(&c.label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    if c.markers {
                        chart
                            .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))?;
                    }
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()?;
            }};
        }
        match (self.log_x, self.log_y) {
            (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)?),
            (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?),
            (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?),
            (true, true) => {
                finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
            }
        }
        root.present()?;
        Ok(())
    }
}

/// The plots of one run's time series, each with its file name: the energies (kinetic, axial,
/// bending, potential, total) against time, and, where the series has them, the area ratio and
/// the captured count, and a tether's tension and lengths. What `snare run` writes into
/// `DIR/plots/`.
pub fn series_plots(
    series: &crate::output::TimeSeries,
    scene: &str,
) -> Vec<(&'static str, LinePlot)> {
    let column = |name: &str| {
        let unit = format!("{name} [");
        series.header.iter().position(|h| h.starts_with(&unit))
    };
    let curve = |name: &str, label: &str| {
        column(name).map(|k| Curve {
            label: label.to_string(),
            points: series.rows.iter().map(|r| (r[0], r[k])).collect(),
            markers: false,
        })
    };
    let plot = |title: &str, y_label: &str, curves: Vec<Curve>| LinePlot {
        title: format!("{scene}: {title}"),
        x_label: "time [s]".to_string(),
        y_label: y_label.to_string(),
        log_x: false,
        log_y: false,
        curves,
    };
    let energies: Vec<Curve> = [
        ("kinetic_energy", "kinetic"),
        ("axial_energy", "axial strain"),
        ("bending_energy", "bending strain"),
        ("potential_energy", "potential (gravity, loads, contact)"),
        ("total_energy", "total"),
    ]
    .into_iter()
    .filter_map(|(name, label)| curve(name, label))
    .collect();
    let mut plots = vec![("energy.png", plot("energies", "energy [J]", energies))];
    if let Some(c) = curve("area_ratio", "area ratio") {
        plots.push((
            "area_ratio.png",
            plot("net area over its design area", "area ratio [1]", vec![c]),
        ));
    }
    if let Some(c) = curve("captured", "captured") {
        plots.push((
            "captured.png",
            plot("spheres the net holds", "captured [1]", vec![c]),
        ));
    }
    if let Some(c) = curve("tether_tension", "tension") {
        plots.push((
            "tether.png",
            plot("the tether's tension", "tension [N]", vec![c]),
        ));
        let lengths = [
            ("tether_length", "chaser to knot"),
            ("tether_paid_out", "paid out (rest length)"),
        ];
        let curves = lengths
            .into_iter()
            .filter_map(|(n, l)| curve(n, l))
            .collect();
        plots.push((
            "tether_length.png",
            plot("the tether's length", "length [m]", curves),
        ));
    }
    plots
}
