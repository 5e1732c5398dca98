//! Snapshots of the configuration at requested times, and their PNG rendering (the view of the
//! paper's Figs. 8–9): every thread drawn as its cubic sampled at 8 points per element, bullets
//! as dots, in an oblique view — the net's plane seen from 30° above it, so both the opening of
//! the net and its travel are visible.

use crate::output::write_atomic_with;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
use snare_engine::Vec3;
use snare_engine::ancf::Shape;
use snare_engine::state::State;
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
    /// Bullet positions (m).
    pub bullets: Vec<Vec3>,
    /// Debris centres and radii (m).
    pub debris: Vec<(Vec3, f64)>,
}

/// Points sampled per element on the cubic.
const SAMPLES: usize = 8;

impl Snapshot {
    /// Sample `st` now.
    pub fn take(st: &State) -> Self {
        // Cable threads are sampled on their cubics; mass–spring threads are their polylines.
        let mut threads: Vec<Vec<Vec3>> = vec![vec![]; st.thread_nodes.len()];
        for el in 0..st.elements.slots.len() {
            let kind = &st.element_kinds[st.elements.kind[el] as usize];
            let e = st.gather(&st.q, el);
            let line = &mut threads[st.elements.thread[el] as usize];
            let first = if line.is_empty() { 0 } else { 1 };
            for k in first..=SAMPLES {
                let sh = Shape::at(k as f64 / SAMPLES as f64, kind.cable.length);
                line.push(sh.position(&e));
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
            bullets,
            debris,
        }
    }
}

/// Times still to be captured, in order; `due` says whether the next is reached.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct SnapshotSchedule {
    times: Vec<f64>,
    next: usize,
    /// The snapshots taken.
    pub taken: Vec<Snapshot>,
}

impl SnapshotSchedule {
    /// Capture at these times (sorted here).
    pub fn new(mut times: Vec<f64>) -> Self {
        times.sort_by(f64::total_cmp);
        SnapshotSchedule {
            times,
            next: 0,
            taken: vec![],
        }
    }

    /// Take every snapshot due at or before `st.time` (within half a step `h`).
    pub fn observe(&mut self, st: &State, h: f64) {
        while self.next < self.times.len() && self.times[self.next] <= st.time + 0.5 * h {
            self.taken.push(Snapshot::take(st));
            self.next += 1;
        }
    }
}

/// Oblique view: screen x along `e₁`, screen y mixing `e₂` (foreshortened) and the travel `d`.
fn project(x: Vec3, axes: (Vec3, Vec3, Vec3)) -> (f64, f64) {
    let (e1, e2, d) = axes;
    let (s, c) = 30f64.to_radians().sin_cos();
    (x.dot(e1), x.dot(d) * c + x.dot(e2) * s)
}

/// Render `shots` as a grid of panels (3 per row) into `path`, seen along the axes
/// `(e₁, e₂, d)`.
pub fn render(
    shots: &[Snapshot],
    axes: (Vec3, Vec3, Vec3),
    title: &str,
    path: &Path,
) -> Result<()> {
    crate::plot::register_font();
    write_atomic_with(path, |tmp| {
        draw(shots, axes, title, tmp).map_err(|e| anyhow!("snapshot: {e}"))
    })
}

fn draw(
    shots: &[Snapshot],
    axes: (Vec3, Vec3, Vec3),
    title: &str,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let cols = shots.len().clamp(1, 3);
    let rows = shots.len().div_ceil(cols).max(1);
    let root =
        BitMapBackend::new(path, (420 * cols as u32, 420 * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22))?;
    // One common scale for every panel, so the panels compare.
    let pts = shots
        .iter()
        .flat_map(|s| {
            s.threads
                .iter()
                .flatten()
                .chain(&s.bullets)
                .chain(s.debris.iter().map(|(x, _)| x))
        })
        .map(|x| project(*x, axes));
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
    let half = 0.55 * (x1 - x0).max(y1 - y0).max(1e-3);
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
            .build_cartesian_2d(
                0.5 * (x0 + x1) - half..0.5 * (x0 + x1) + half,
                0.5 * (y0 + y1) - half..0.5 * (y0 + y1) + half,
            )?;
        // Spheres first (behind the net), to scale: the panel is ~400 px across 2·half metres.
        let px = 400.0 / (2.0 * half);
        chart.draw_series(shot.debris.iter().map(|(x, r)| {
            Circle::new(
                project(*x, axes),
                ((r * px) as i32).max(1),
                RGBColor(120, 120, 120).stroke_width(1),
            )
        }))?;
        for line in &shot.threads {
            chart.draw_series(LineSeries::new(
                line.iter().map(|x| project(*x, axes)),
                RGBColor(31, 119, 180).stroke_width(1),
            ))?;
        }
        chart.draw_series(
            shot.bullets
                .iter()
                .map(|x| Circle::new(project(*x, axes), 4, RGBColor(214, 39, 40).filled())),
        )?;
    }
    root.present()?;
    Ok(())
}
