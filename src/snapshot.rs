//! Snapshots of the configuration at requested times, and their PNG rendering (the view of the
//! paper's Figs. 8–9): every thread drawn as its cubic sampled at 8 points per element and
//! coloured by its tension, bullets as red dots, spheres as discs to scale (filled green when
//! captured), a drawstring as a black loop through its rings, a tether as a purple line from
//! its chaser (a purple square) to its knot, on axes in metres. Two views ([`View`]): oblique — the net's plane seen from 30°
//! above it, so both the opening of the net and its travel are visible — and from the side,
//! along the net's second axis, where the travel is the vertical and a sphere leaving the net
//! is seen leaving.

#[cfg(feature = "plot")]
use crate::output::write_atomic_with;
use anyhow::Result;
#[cfg(feature = "plot")]
use anyhow::anyhow;
#[cfg(feature = "plot")]
use plotters::prelude::*;
use snare_engine::Vec3;
use snare_engine::ancf::Shape;
use snare_engine::body::outline_points;
use snare_engine::state::State;
use snare_systems::metrics::capture::CaptureObserver;
use std::path::Path;

/// The geometry of one moment.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// Time (s).
    pub time: f64,
    /// Panel caption; `t = …` when empty.
    pub label: String,
    /// Thread polylines (m).
    pub threads: Vec<Vec<Vec3>>,
    /// The axial tension `EA max(ε, 0) |r_x|` at the middle of each segment of `threads` (N;
    /// empty for a mass–spring thread).
    #[serde(default)]
    pub tension: Vec<Vec<f64>>,
    /// Bullet positions (m).
    pub bullets: Vec<Vec3>,
    /// Debris centres and radii (m).
    pub debris: Vec<(Vec3, f64)>,
    /// Whether each sphere is captured (empty without a capture observer).
    #[serde(default)]
    pub captured: Vec<bool>,
    /// The drawstring's rings in loop order (m; empty without one).
    #[serde(default)]
    pub drawstring: Vec<Vec3>,
    /// The tether's chaser and knot (m; empty without one).
    #[serde(default)]
    pub tether: Vec<Vec3>,
    /// Points of each rigid body's surface whose projected hull is its outline (m; empty
    /// without bodies).
    #[serde(default)]
    pub bodies: Vec<Vec<Vec3>>,
}

/// Surface points per rigid body in a snapshot.
const OUTLINE_POINTS: usize = 400;

/// Points sampled per element on the cubic.
const SAMPLES: usize = 8;

impl Snapshot {
    /// Sample `st` now, with the captured spheres of `capture` if given.
    pub fn take(st: &State, capture: Option<&mut CaptureObserver>) -> Self {
        // Cable threads are sampled on their cubics; mass–spring threads are their polylines.
        let mut threads: Vec<Vec<Vec3>> = vec![vec![]; st.thread_nodes.len()];
        let mut tension: Vec<Vec<f64>> = vec![vec![]; st.thread_nodes.len()];
        for el in 0..st.elements.slots.len() {
            let kind = &st.element_kinds[st.elements.kind[el] as usize];
            let e = st.gather(&st.q, el);
            let thread = st.elements.thread[el] as usize;
            let first = if threads[thread].is_empty() { 0 } else { 1 };
            for k in first..=SAMPLES {
                let sh = Shape::at(k as f64 / SAMPLES as f64, kind.cable.length);
                threads[thread].push(sh.position(&e));
            }
            // At the middle of each segment: inside the element, where the strain is the
            // element's (its end gradients are coordinates of their own, and a slack net's
            // can be stretched far beyond any Gauss point's strain).
            for k in 0..SAMPLES {
                let xi = (k as f64 + 0.5) / SAMPLES as f64;
                tension[thread].push(kind.cable.tension_at(&e, xi).max(0.0));
            }
        }
        for (line, nodes) in threads.iter_mut().zip(&st.thread_nodes) {
            if line.is_empty() {
                line.extend(nodes.iter().map(|&s| State::slot(&st.q, s)));
            }
        }
        let bullets = st.bullets.iter().map(|&s| State::slot(&st.q, s)).collect();
        let debris = st
            .particles
            .slots
            .iter()
            .zip(&st.particles.radius)
            .map(|(&s, &r)| (State::slot(&st.q, s), r))
            .collect();
        Snapshot {
            time: st.time,
            label: String::new(),
            threads,
            tension,
            bullets,
            debris,
            captured: capture.map_or(vec![], |c| c.captured(st)),
            drawstring: (st.drawstring.iter())
                .flat_map(|d| d.slots.iter().map(|&s| State::slot(&st.q, s)))
                .collect(),
            tether: (st.tether.iter())
                .flat_map(|t| t.slots.map(|s| State::slot(&st.q, s)))
                .collect(),
            bodies: (0..st.bodies.len())
                .map(|k| {
                    let pose = st
                        .bodies
                        .shape_pose(k, State::slot(&st.q, st.bodies.slots[k]));
                    outline_points(&st.bodies.shape[k], pose, OUTLINE_POINTS)
                })
                .collect(),
        }
    }
}

/// Times still to be captured, in order, and the moment of the net's largest area so far.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct SnapshotSchedule {
    times: Vec<f64>,
    next: usize,
    /// The snapshots taken at the requested times.
    pub taken: Vec<Snapshot>,
    /// The snapshot at the largest area ratio seen at an output sample, and that ratio.
    #[serde(default)]
    pub peak: Option<(Snapshot, f64)>,
}

impl SnapshotSchedule {
    /// Capture at these times (sorted here).
    pub fn new(mut times: Vec<f64>) -> Self {
        times.sort_by(f64::total_cmp);
        SnapshotSchedule {
            times,
            next: 0,
            taken: vec![],
            peak: None,
        }
    }

    /// Keep `st` as the peak's snapshot if its area ratio `ratio` is the largest yet.
    pub fn observe_area(&mut self, st: &State, ratio: f64, capture: Option<&mut CaptureObserver>) {
        if self.peak.as_ref().is_none_or(|(_, top)| ratio > *top) {
            let mut shot = Snapshot::take(st, capture);
            shot.label = format!("peak area {ratio:.3}, t = {:.3} s", st.time);
            self.peak = Some((shot, ratio));
        }
    }

    /// Every `stride`-th snapshot taken and the peak's, in time order: the panels of a run's
    /// pictures.
    pub fn panels(&self, stride: usize) -> Vec<Snapshot> {
        let mut all: Vec<Snapshot> = self.taken.iter().step_by(stride.max(1)).cloned().collect();
        all.extend(self.peak.iter().map(|(s, _)| s.clone()));
        all.sort_by(|a, b| a.time.total_cmp(&b.time));
        all
    }

    /// Take every snapshot due at or before `st.time` (within half a step `h`), marking the
    /// spheres `capture` counts as captured.
    pub fn observe(&mut self, st: &State, h: f64, mut capture: Option<&mut CaptureObserver>) {
        while self.next < self.times.len() && self.times[self.next] <= st.time + 0.5 * h {
            self.taken.push(Snapshot::take(st, capture.as_deref_mut()));
            self.next += 1;
        }
    }
}

/// How a snapshot is seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Screen x along `e₁`, screen y mixing `e₂` (foreshortened) and the travel `d`: the net's
    /// plane seen from 30° above it.
    Oblique,
    /// From the side, along `e₂`: screen x along `e₁`, screen y the travel `d`.
    Side,
}

#[cfg(feature = "plot")]
impl View {
    fn project(self, x: Vec3, (e1, e2, d): (Vec3, Vec3, Vec3)) -> (f64, f64) {
        match self {
            View::Oblique => {
                let (s, c) = 30f64.to_radians().sin_cos();
                (x.dot(e1), x.dot(d) * c + x.dot(e2) * s)
            }
            View::Side => (x.dot(e1), x.dot(d)),
        }
    }

    fn caption(self) -> &'static str {
        match self {
            View::Oblique => "oblique: 30° above the net's plane; x along e1 [m]",
            View::Side => "side: along e2; x along e1, up the travel [m]",
        }
    }
}

/// Render `shots` of a net travelling along `travel` into `dir` in both views: oblique as
/// `snapshots.png`, from the side as `snapshots_side.png`, titled after `name` (a run's
/// scene, a study).
pub fn render_views(shots: &[Snapshot], travel: Vec3, name: &str, dir: &Path) -> Result<()> {
    let title = format!("{name}: the net at {} moments", shots.len());
    for (view, file) in [
        (View::Oblique, "snapshots.png"),
        (View::Side, "snapshots_side.png"),
    ] {
        render(
            shots,
            snare_engine::net::net_axes(travel),
            view,
            &title,
            &dir.join(file),
        )?;
    }
    Ok(())
}

/// Render `shots` as a grid of panels (3 per row) into `path`, seen along the axes
/// `(e₁, e₂, d)` in `view`; nothing without the `plot` feature.
pub fn render(
    shots: &[Snapshot],
    axes: (Vec3, Vec3, Vec3),
    view: View,
    title: &str,
    path: &Path,
) -> Result<()> {
    #[cfg(feature = "plot")]
    {
        crate::plot::register_font();
        write_atomic_with(path, |tmp| {
            let root = BitMapBackend::new(tmp, grid_size(shots.len())).into_drawing_area();
            let scale = Scale::of(shots, (axes, view));
            draw(&root, shots, &scale, (axes, view), title)
                .and_then(|()| Ok(root.present()?))
                .map_err(|e| anyhow!("snapshot: {e}"))
        })
    }
    #[cfg(not(feature = "plot"))]
    {
        let _ = (shots, axes, view, title, path);
        Ok(())
    }
}

/// Render `frames` as an animated GIF at `path`, one panel a frame, `delay_ms` apart, seen
/// along `axes` in `view` on one scale and one tension colouring; nothing without the `plot`
/// feature.
pub fn render_movie(
    frames: &[Snapshot],
    axes: (Vec3, Vec3, Vec3),
    view: View,
    title: &str,
    (path, delay_ms): (&Path, u32),
) -> Result<()> {
    #[cfg(feature = "plot")]
    {
        crate::plot::register_font();
        write_atomic_with(path, |tmp| {
            let movie = || -> Result<(), Box<dyn std::error::Error>> {
                let root = BitMapBackend::gif(tmp, grid_size(1), delay_ms)?.into_drawing_area();
                let scale = Scale::of(frames, (axes, view));
                for frame in frames {
                    draw(
                        &root,
                        std::slice::from_ref(frame),
                        &scale,
                        (axes, view),
                        title,
                    )?;
                    root.present()?;
                }
                Ok(())
            };
            movie().map_err(|e| anyhow!("movie: {e}"))
        })
    }
    #[cfg(not(feature = "plot"))]
    {
        let _ = (frames, axes, view, title, path, delay_ms);
        Ok(())
    }
}

/// The colour of tension `t` on a scale to `top` (N): blue when slack, through green, to red.
#[cfg(feature = "plot")]
fn tension_colour(t: f64, top: f64) -> RGBColor {
    let u = if top > 0.0 {
        (t / top).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |a: f64, b: f64, w: f64| (a + (b - a) * w) as u8;
    if u < 0.5 {
        let w = 2.0 * u;
        RGBColor(
            mix(31.0, 44.0, w),
            mix(119.0, 160.0, w),
            mix(180.0, 44.0, w),
        )
    } else {
        let w = 2.0 * u - 1.0;
        RGBColor(mix(44.0, 214.0, w), mix(160.0, 39.0, w), mix(44.0, 40.0, w))
    }
}

/// What every panel of a picture, or every frame of a movie, is drawn on, so that they
/// compare: one tension colouring and one square window `(centre, half width)` in metres.
#[cfg(feature = "plot")]
struct Scale {
    top_tension: f64,
    centre: (f64, f64),
    half: f64,
}

#[cfg(feature = "plot")]
impl Scale {
    /// The scale that holds every point of `all` seen along `axes` in `view`.
    fn of(all: &[Snapshot], (axes, view): ((Vec3, Vec3, Vec3), View)) -> Self {
        let top_tension =
            (all.iter().flat_map(|s| s.tension.iter().flatten())).fold(0.0f64, |m, t| m.max(*t));
        let pts = all
            .iter()
            .flat_map(|s| {
                s.threads
                    .iter()
                    .flatten()
                    .chain(&s.bullets)
                    .chain(s.debris.iter().map(|(x, _)| x))
                    .chain(s.bodies.iter().flatten())
            })
            .map(|x| view.project(*x, axes));
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        Scale {
            top_tension,
            centre: (0.5 * (x0 + x1), 0.5 * (y0 + y1)),
            half: 0.55 * (x1 - x0).max(y1 - y0).max(1e-3),
        }
    }
}

/// The grid of panels `shots` (3 per row) and its title on `root`, on `scale`.
#[cfg(feature = "plot")]
fn draw(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    shots: &[Snapshot],
    scale: &Scale,
    (axes, view): ((Vec3, Vec3, Vec3), View),
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let project = |x: Vec3| view.project(x, axes);
    let cols = shots.len().clamp(1, 3);
    let rows = shots.len().div_ceil(cols).max(1);
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(header(shots.len()));
    let (top_tension, half, (cx, cy)) = (scale.top_tension, scale.half, scale.centre);
    let (head, legend) = top.split_vertically(30);
    head.titled(title, ("sans-serif", 22))?;
    let tension = format!(
        "Threads by tension: blue slack, green {:.0} N, red {:.0} N;",
        0.5 * top_tension,
        top_tension
    );
    let mut rest = "spheres to scale, filled green when captured; bullets red".to_string();
    if shots.iter().any(|s| !s.drawstring.is_empty()) {
        rest += "; drawstring black";
    }
    if shots.iter().any(|s| !s.tether.is_empty()) {
        rest += "; tether purple";
    }
    if shots.iter().any(|s| !s.bodies.is_empty()) {
        rest += "; rigid bodies steel blue";
    }
    rest += ".";
    // On one line above a row of panels; on three above a single one.
    let lines = match cols {
        1 => vec![view.caption().to_string(), tension, rest],
        _ => vec![format!("{}. {tension} {rest}", view.caption())],
    };
    let size = if cols == 1 { 12 } else { 15 };
    for (k, line) in lines.into_iter().enumerate() {
        legend.draw(&Text::new(
            line,
            (10, 4 + 16 * k as i32),
            ("sans-serif", size),
        ))?;
    }
    let panels = body.split_evenly((rows, cols));
    for (shot, panel) in shots.iter().zip(panels) {
        let mut chart = ChartBuilder::on(&panel)
            .caption(
                if shot.label.is_empty() {
                    format!("t = {:.3} s", shot.time)
                } else {
                    shot.label.clone()
                },
                ("sans-serif", 18),
            )
            .margin(8)
            .x_label_area_size(22)
            .y_label_area_size(34)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(5)
            .label_style(("sans-serif", 12))
            .draw()?;
        // Spheres first (behind the net), to scale: the plot area is ~360 px across 2·half m.
        let px = 360.0 / (2.0 * half);
        let grey = RGBColor(120, 120, 120);
        let green = RGBColor(0, 140, 60);
        chart.draw_series(shot.debris.iter().enumerate().map(|(i, (x, r))| {
            let style = if shot.captured.get(i) == Some(&true) {
                green.mix(0.6).filled()
            } else {
                grey.stroke_width(1)
            };
            Circle::new(project(*x), ((r * px) as i32).max(1), style)
        }))?;
        let steel = RGBColor(70, 110, 170);
        for body in &shot.bodies {
            let outline = hull(body.iter().map(|x| project(*x)).collect());
            chart.draw_series([Polygon::new(outline.clone(), steel.mix(0.35).filled())])?;
            let closed = outline.iter().chain(outline.first()).copied();
            chart.draw_series(LineSeries::new(closed, steel.stroke_width(1)))?;
        }
        for (k, line) in shot.threads.iter().enumerate() {
            let tension = shot.tension.get(k).filter(|t| t.len() + 1 == line.len());
            for (j, pair) in line.windows(2).enumerate() {
                let t = tension.map_or(0.0, |t| t[j]);
                chart.draw_series(LineSeries::new(
                    pair.iter().map(|x| project(*x)),
                    tension_colour(t, top_tension).stroke_width(1),
                ))?;
            }
        }
        if let Some(first) = shot.drawstring.first() {
            let ring = shot.drawstring.iter().chain([first]).map(|x| project(*x));
            chart.draw_series(LineSeries::new(ring, BLACK.stroke_width(2)))?;
        }
        if let [chaser, _] = shot.tether[..] {
            let purple = RGBColor(120, 40, 160);
            let line = shot.tether.iter().map(|x| project(*x));
            chart.draw_series(LineSeries::new(line, purple.stroke_width(2)))?;
            let (x, y) = project(chaser);
            let d = 6.0 / px;
            chart.draw_series([Rectangle::new(
                [(x - d, y - d), (x + d, y + d)],
                purple.filled(),
            )])?;
        }
        chart.draw_series(
            shot.bullets
                .iter()
                .map(|x| Circle::new(project(*x), 4, RGBColor(214, 39, 40).filled())),
        )?;
    }
    Ok(())
}

/// The convex hull of `points` in counter-clockwise order (Andrew's monotone chain): a rigid
/// body's outline from its projected surface points.
#[cfg(feature = "plot")]
fn hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.partial_cmp(b).expect("finite points"));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    for pass in [
        &points[..],
        &points.iter().rev().copied().collect::<Vec<_>>()[..],
    ] {
        let start = out.len();
        for &p in pass {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0
            {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

/// The picture size of a grid of `n` panels, 3 per row.
#[cfg(feature = "plot")]
fn grid_size(n: usize) -> (u32, u32) {
    let cols = n.clamp(1, 3);
    (
        420 * cols as u32,
        440 * n.div_ceil(cols).max(1) as u32 + header(n),
    )
}

/// The height of the title and legend above `n` panels (the legend takes three lines above a
/// single panel).
#[cfg(feature = "plot")]
fn header(n: usize) -> u32 {
    if n == 1 { 82 } else { 64 }
}
