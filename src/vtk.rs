//! ParaView frames: one VTK XML PolyData file (`.vtp`) per frame and a `.pvd` collection that
//! lists them with their times, so ParaView (or any VTK reader) plays the run back, and
//! `frames.py`, a ParaView script that opens them styled ([`FrameWriter::observe`]).
//!
//! A frame holds every thread as a polyline sampled on its cubic (`samples` points per element,
//! so the curvature between nodes shows), with point data `tension` (the axial force, N) and
//! `strain` (`ε`, the thread's strain measure), both taken at the element's Gauss points as its
//! axial rule defines them (`CableElement::strain_at`) and interpolated between them (so a
//! frame's largest tension is at most the time series' `max_tension`), `radius` (m), `velocity` (m/s, three components), `thread` and `element`
//! (numbered over all threads); every debris sphere as a vertex at its centre with its
//! `radius`, `velocity`, `id` (the cloud's number of the sphere, a CSV cloud's own; −1
//! elsewhere), `captured` (1 if the net holds it) and `contact_force` (N: the total force of
//! its thread and sphere contacts, springs, dashpots and friction, in the step's last force
//! evaluation; zero on other points); every bullet as a vertex on its node; and a drawstring
//! as a closed polyline through its rings, its `tension` the string's one tension; a tether as a
//! line from its chaser (a vertex too) to its knot, at the tether's tension; every rigid body
//! as its surface's triangles (polygons), each point with the body's velocity there and the
//! body's number (from 0, in the scene's order) as its `id`.
//! `kind` tells them apart (0 thread point, 1 sphere, 2 bullet, 3 drawstring ring, 4 tether
//! end: the chaser, then the knot, 5 body). Mass–spring threads are
//! polylines through their nodes with the spring tensions averaged onto the nodes. The
//! simulated time is in the field data `TimeValue`. Files are VTK's XML with the arrays'
//! values appended raw, little-endian (`encoding="raw"`: readers get the values exactly, with
//! no number formatted or parsed; a frame of the paper's capture is 118 kB, against 126 kB
//! as shortest round-trip ASCII), and written atomically; the collection is rewritten
//! after each frame, so a killed run leaves a playable one.

use crate::output::write_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use snare_engine::ancf::Shape;
use snare_engine::math::GAUSS5;
use snare_engine::state::State;
use snare_engine::{Real, Vec3};
use snare_systems::contact::ContactSystem;
use snare_systems::metrics::capture::CaptureObserver;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Writes frames at a fixed simulated-time interval (the run offers it every output sample, so
/// frames are at most as frequent as the time-series rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameWriter {
    /// Output folder: `frames.pvd` and `frames/frame_NNNNN.vtp` go here.
    pub dir: PathBuf,
    /// Simulated time between frames (s).
    pub every_s: Real,
    /// Points per element along each thread (≥ 1).
    pub samples: usize,
    next: Real,
    /// `(time, file relative to dir)` of the frames written.
    pub written: Vec<(Real, String)>,
    /// What wrote the frames, kept in `frames.pvd` as a comment (set by the simulation that
    /// takes the writer).
    #[serde(default)]
    pub provenance: Option<crate::provenance::Provenance>,
}

/// What a frame's point is ([`Frame::kind`]).
const THREAD_POINT: i64 = 0;
/// A debris sphere's centre.
const SPHERE: i64 = 1;
/// A bullet's node.
const BULLET: i64 = 2;
/// A drawstring's ring.
const RING: i64 = 3;
/// A tether's end (chaser or knot).
const TETHER_END: i64 = 4;
/// A point of a rigid body's surface.
const BODY: i64 = 5;

/// The geometry and point data of one frame.
#[derive(Debug, Default)]
struct Frame {
    points: Vec<Vec3>,
    tension: Vec<Real>,
    /// The thread's strain `ε` ([`snare_engine::ancf::CableElement::strain_at`]), between the
    /// Gauss points as `tension` is; 0 off threads.
    strain: Vec<Real>,
    radius: Vec<Real>,
    velocity: Vec<Vec3>,
    /// A sphere's number ([`State`]'s `particles.id`); −1 on a thread.
    id: Vec<i64>,
    /// [`THREAD_POINT`], [`SPHERE`], [`BULLET`], [`RING`], [`TETHER_END`] or [`BODY`].
    kind: Vec<i64>,
    /// The thread a thread point or bullet is on (−1 for a sphere).
    thread: Vec<i64>,
    /// The element a thread point is sampled on, numbered over all threads (−1 elsewhere).
    element: Vec<i64>,
    /// 1 for a sphere the net holds (the capture count's), else 0.
    captured: Vec<i64>,
    /// A sphere's total contact force (N; zero elsewhere).
    contact_force: Vec<Vec3>,
    lines: Vec<Vec<usize>>,
    verts: Vec<usize>,
    /// The bodies' surface triangles.
    polys: Vec<Vec<usize>>,
}

impl FrameWriter {
    /// Frames every `every_s` seconds of simulated time (the first at the start) into `dir`.
    pub fn new(dir: PathBuf, every_s: Real, samples: usize) -> Self {
        FrameWriter {
            dir,
            every_s,
            samples: samples.max(1),
            next: 0.0,
            written: vec![],
            provenance: None,
        }
    }

    /// Write the frames from now on into `dir` (a run resumed into another output folder),
    /// copying those already written there, so its `frames.pvd` lists files beside it (the
    /// command line gives a writer an absolute folder, so a checkpoint resumed from another
    /// working folder finds the earlier frames).
    pub fn move_to(&mut self, dir: PathBuf) -> Result<()> {
        if self.dir == dir || crate::output::same_path(&self.dir, &dir) {
            return Ok(());
        }
        for (_, name) in &self.written {
            let (from, to) = (self.dir.join(name), dir.join(name));
            std::fs::create_dir_all(to.parent().unwrap_or(&dir))?;
            std::fs::copy(&from, &to).with_context(|| {
                format!(
                    "copying the frame {} into {}",
                    from.display(),
                    dir.display()
                )
            })?;
        }
        self.dir = dir;
        if !self.written.is_empty() {
            write_atomic(&self.dir.join("frames.pvd"), self.collection().as_bytes())?;
        }
        Ok(())
    }

    /// Write a frame if one is due at `st.time` (within half a step `h`), the spheres `capture`
    /// holds marked `captured` and each sphere's `contact_force` the last evaluation's of
    /// `contact` (zero without); with the first, `frames.py` (a ParaView script that opens
    /// them).
    pub fn observe(
        &mut self,
        st: &State,
        h: Real,
        capture: Option<&mut CaptureObserver>,
        contact: Option<&ContactSystem>,
    ) -> Result<()> {
        if st.time + 0.5 * h < self.next {
            return Ok(());
        }
        let name = format!("frames/frame_{:05}.vtp", self.written.len());
        let captured = capture.map_or(vec![], |c| c.captured(st));
        let forces = contact.map_or(vec![], |c| c.sphere_forces(st));
        write_atomic(
            &self.dir.join(&name),
            &self.frame(st, &captured, &forces).to_vtp(st.time),
        )?;
        if self.written.is_empty() {
            write_atomic(&self.dir.join("frames.py"), PARAVIEW_SCRIPT.as_bytes())?;
        }
        self.written.push((st.time, name));
        write_atomic(&self.dir.join("frames.pvd"), self.collection().as_bytes())?;
        // The first multiple of the interval past this sample (not a loop of additions: an
        // interval far below the step took as many as there are intervals in it).
        let now = st.time + 0.5 * h;
        self.next = ((now / self.every_s).floor() + 1.0) * self.every_s;
        Ok(())
    }

    fn frame(&self, st: &State, captured: &[bool], forces: &[Vec3]) -> Frame {
        let mut f = Frame::default();
        let n = self.samples;
        for (t, nodes) in st.thread_nodes.iter().enumerate() {
            let elements = st.elements.of_thread(t);
            let first = f.points.len();
            if elements.is_empty() {
                self.spring_thread(st, nodes, &mut f);
                f.element.resize(f.points.len(), -1);
            } else {
                for el in elements.clone() {
                    let kind = &st.element_kinds[st.elements.kind[el] as usize];
                    let (e, ed) = (st.gather(&st.q, el), st.gather(&st.v, el));
                    let l = kind.cable.length;
                    let tension = GAUSS5.points.map(|xi| kind.cable.tension_at(&e, xi));
                    let strain = GAUSS5.points.map(|xi| kind.cable.strain_at(&e, xi));
                    let last = el + 1 == elements.end;
                    for i in 0..n + usize::from(last) {
                        let xi = i as Real / n as Real;
                        let sh = Shape::at(xi, l);
                        f.points.push(sh.position(&e));
                        f.velocity.push(sh.position(&ed));
                        f.tension.push(between_gauss_points(xi, &tension));
                        f.strain.push(between_gauss_points(xi, &strain));
                        f.radius.push(kind.radius);
                        f.element.push(el as i64);
                    }
                }
            }
            f.strain.resize(f.points.len(), 0.0);
            f.thread.resize(f.points.len(), t as i64);
            f.lines.push((first..f.points.len()).collect());
        }
        // The threads' points carry no sphere number.
        let threads = f.points.len();
        f.id.resize(threads, -1);
        f.kind.resize(threads, THREAD_POINT);
        f.captured.resize(threads, 0);
        f.contact_force.resize(threads, Vec3::ZERO);
        let slot = |s: u32, kind: i64| Point {
            slot: (State::slot(&st.q, s), State::slot(&st.v, s)),
            kind,
            ..Point::default()
        };
        for (k, &s) in st.particles.slots.iter().enumerate() {
            f.verts.push(f.points.len());
            f.push(Point {
                radius: st.particles.radius[k],
                // At most i64::MAX: CSV clouds refuse larger ids, lattices count from 1.
                id: st.particles.id[k] as i64,
                captured: i64::from(captured.get(k).copied().unwrap_or(false)),
                contact_force: forces.get(k).copied().unwrap_or(Vec3::ZERO),
                ..slot(s, SPHERE)
            });
        }
        // Each bullet as a point of its own, on its node (the thread it is on).
        for &s in &st.bullets {
            let thread = st.thread_nodes.iter().position(|nodes| nodes.contains(&s));
            f.verts.push(f.points.len());
            f.push(Point {
                thread: thread.map_or(-1, |t| t as i64),
                ..slot(s, BULLET)
            });
        }
        // The drawstring: its rings, closed into one line, at the string's tension.
        if let Some(d) = &st.drawstring {
            let x: Vec<Vec3> = d.slots.iter().map(|&s| State::slot(&st.q, s)).collect();
            let tension = d.string.evaluate(&x, st.time, 1.0, &mut vec![]).tension;
            let first = f.points.len();
            for &s in &d.slots {
                f.push(Point {
                    tension,
                    ..slot(s, RING)
                });
            }
            f.lines
                .push((first..f.points.len()).chain([first]).collect());
        }
        // The tether: a line from the chaser (a vertex of its own) to the knot.
        if let Some(t) = &st.tether {
            let tension = t.evaluate(st).law.tension;
            let first = f.points.len();
            f.verts.push(first);
            for &s in &t.slots {
                f.push(Point {
                    tension,
                    ..slot(s, TETHER_END)
                });
            }
            f.lines.push(vec![first, first + 1]);
        }
        // The bodies: their surfaces at their poses, each point moving as the body does there.
        let b = &st.bodies;
        for k in 0..b.len() {
            let c = State::slot(&st.q, b.slots[k]);
            let (v, omega) = (State::slot(&st.v, b.slots[k]), b.angular_velocity(k));
            let (rotation, translation) = b.shape_pose(k, c);
            let (vertices, triangles) = snare_engine::body::surface(&b.shape[k]);
            let first = f.points.len();
            for y in vertices {
                let p = rotation * y + translation;
                f.push(Point {
                    slot: (p, v + omega.cross(p - c)),
                    id: k as i64,
                    kind: BODY,
                    ..Point::default()
                });
            }
            (f.polys).extend(
                triangles
                    .iter()
                    .map(|t| t.map(|i| first + i as usize).to_vec()),
            );
        }
        f
    }

    /// A mass–spring thread: its nodes, with each node's tension the mean of its springs'.
    fn spring_thread(&self, st: &State, nodes: &[u32], f: &mut Frame) {
        let mut tension = vec![(0.0, 0u32); nodes.len()];
        for (k, &[i, j]) in st.springs.slots.iter().enumerate() {
            let (Some(a), Some(b)) = (
                nodes.iter().position(|&s| s == i),
                nodes.iter().position(|&s| s == j),
            ) else {
                continue;
            };
            let spring = st.springs.spring[k].forces(
                State::slot(&st.q, i),
                State::slot(&st.q, j),
                Vec3::ZERO,
                Vec3::ZERO,
            );
            for m in [a, b] {
                tension[m].0 += spring.tension;
                tension[m].1 += 1;
            }
        }
        for (m, &s) in nodes.iter().enumerate() {
            f.points.push(State::slot(&st.q, s));
            f.velocity.push(State::slot(&st.v, s));
            f.tension.push(tension[m].0 / tension[m].1.max(1) as Real);
            f.radius.push(0.0);
        }
    }

    fn collection(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" \
             byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        // JSON has no `--`, which would end the comment.
        if let Some(p) = &self.provenance {
            let json = serde_json::to_string(p).unwrap_or_default();
            let _ = writeln!(s, "<!-- snare provenance: {json} -->");
        }
        for (t, file) in &self.written {
            let _ = writeln!(
                s,
                "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>"
            );
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        s
    }
}

/// The tension at `xi` of an element whose tensions at its Gauss points ([`GAUSS5`]) are
/// `gauss`: linear between the points, the outer points' value beyond them. The element defines
/// its strain where the quadrature samples it; the cubic's gradient at the element's ends is an
/// extrapolation (`scenes/paper_capture.ron` with `--frames-every 0.05`: the ends of bent, slack
/// elements read up to 57 kN where the time series' `max_tension` peaks at 2.7 kN; sampled
/// this way the frames' largest is 2.6 kN). So no sample exceeds the element's largest
/// Gauss-point tension, which `max_tension` reports.
fn between_gauss_points(xi: Real, gauss: &[Real; 5]) -> Real {
    let g = &GAUSS5.points;
    if xi <= g[0] {
        return gauss[0];
    }
    for k in 1..5 {
        if xi <= g[k] {
            let w = (xi - g[k - 1]) / (g[k] - g[k - 1]);
            return gauss[k - 1] + w * (gauss[k] - gauss[k - 1]);
        }
    }
    gauss[4]
}

/// `frames.py`, written beside `frames.pvd`: run by `pvpython frames.py` (ParaView 5.10 or
/// later) or pasted into ParaView's Python shell from the frames' folder, it opens the series
/// with the threads coloured by tension, the spheres as spheres of their radius, captured
/// ones coloured apart, and the bodies' surfaces half transparent.
const PARAVIEW_SCRIPT: &str = r#"# Open snare's frames in ParaView: `pvpython frames.py`, or paste into ParaView's Python shell
# with this folder as the working folder. Point arrays: tension (N), strain, radius (m),
# velocity (m/s), id (a sphere's, or a body's number), kind (0 thread point, 1 sphere, 2 bullet,
# 3 drawstring ring, 4 tether end, 5 body), thread, element, captured (1 for a sphere the net
# holds), contact_force (N, a sphere's).
import os
from paraview.simple import *

here = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.getcwd()
frames = PVDReader(FileName=os.path.join(here, "frames.pvd"))
view = GetActiveViewOrCreate("RenderView")

threads = Threshold(Input=frames, Scalars=["POINTS", "kind"], LowerThreshold=0, UpperThreshold=0)
shown = Show(threads, view)
ColorBy(shown, ("POINTS", "tension"))
shown.SetScalarBarVisibility(view, True)

spheres = Threshold(Input=frames, Scalars=["POINTS", "kind"], LowerThreshold=1, UpperThreshold=1)
balls = Glyph(Input=spheres, GlyphType="Sphere")
balls.ScaleArray = ["POINTS", "radius"]
balls.ScaleFactor = 2.0  # the glyph's radius is 0.5
balls.GlyphMode = "All Points"
ColorBy(Show(balls, view), ("POINTS", "captured"))

bullets = Threshold(Input=frames, Scalars=["POINTS", "kind"], LowerThreshold=2, UpperThreshold=2)
Show(bullets, view).PointSize = 8

bodies = Threshold(Input=frames, Scalars=["POINTS", "kind"], LowerThreshold=5, UpperThreshold=5)
Show(bodies, view).Opacity = 0.6

view.ResetCamera()
Render()
"#;

/// A frame's XML with its arrays' values appended raw ([`Appended::finish`]).
#[derive(Default)]
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    /// A `DataArray` of `components` per tuple whose little-endian values are `bytes`: its XML
    /// points at its block in the appended data, which holds the block's byte count (the file's
    /// `header_type`, `UInt64`) and then the values.
    fn array(&mut self, name: &str, kind: &str, components: usize, bytes: Vec<u8>) {
        let _ = writeln!(
            self.xml,
            "<DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
             format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        self.data.extend((bytes.len() as u64).to_le_bytes());
        self.data.extend(bytes);
    }

    fn floats(&mut self, name: &str, components: usize, values: impl Iterator<Item = Real>) {
        let bytes = values.flat_map(Real::to_le_bytes).collect();
        self.array(name, "Float64", components, bytes);
    }

    fn ints(&mut self, name: &str, values: impl Iterator<Item = i64>) {
        self.array(
            name,
            "Int64",
            1,
            values.flat_map(i64::to_le_bytes).collect(),
        );
    }

    fn vectors(&mut self, name: &str, v: &[Vec3]) {
        self.floats(name, 3, v.iter().flat_map(|p| p.to_array()));
    }

    /// Connectivity and offsets of cells given as point lists.
    fn cells(&mut self, tag: &str, cells: &[Vec<usize>]) {
        if cells.is_empty() {
            return;
        }
        let _ = writeln!(self.xml, "<{tag}>");
        self.ints("connectivity", cells.iter().flatten().map(|&i| i as i64));
        let offsets = cells.iter().scan(0, |o, c| {
            *o += c.len() as i64;
            Some(*o)
        });
        self.ints("offsets", offsets);
        let _ = writeln!(self.xml, "</{tag}>");
    }

    /// The file: the XML, closed, and the appended data after it (VTK's `encoding="raw"`: an
    /// underscore, then the blocks).
    fn finish(mut self) -> Vec<u8> {
        self.xml
            .push_str("</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_");
        let mut file = self.xml.into_bytes();
        file.extend(self.data);
        file.extend(b"\n</AppendedData>\n</VTKFile>\n");
        file
    }
}

/// The data of one point off the threads' lines (a sphere, a bullet, a ring): its position and
/// velocity, and each array's value there (0 or −1 where it does not apply).
struct Point {
    slot: (Vec3, Vec3),
    tension: Real,
    radius: Real,
    id: i64,
    kind: i64,
    thread: i64,
    captured: i64,
    contact_force: Vec3,
}

impl Default for Point {
    fn default() -> Self {
        Point {
            slot: (Vec3::ZERO, Vec3::ZERO),
            tension: 0.0,
            radius: 0.0,
            id: -1,
            kind: THREAD_POINT,
            thread: -1,
            captured: 0,
            contact_force: Vec3::ZERO,
        }
    }
}

impl Frame {
    /// Add `p` to every array (no strain and no element off the threads).
    fn push(&mut self, p: Point) {
        self.points.push(p.slot.0);
        self.velocity.push(p.slot.1);
        self.tension.push(p.tension);
        self.strain.push(0.0);
        self.radius.push(p.radius);
        self.id.push(p.id);
        self.kind.push(p.kind);
        self.thread.push(p.thread);
        self.element.push(-1);
        self.captured.push(p.captured);
        self.contact_force.push(p.contact_force);
    }

    fn to_vtp(&self, time: Real) -> Vec<u8> {
        let verts: Vec<Vec<usize>> = self.verts.iter().map(|&v| vec![v]).collect();
        let mut a = Appended::default();
        a.xml.push_str(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n<FieldData>\n",
        );
        let _ = writeln!(
            a.xml,
            "<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" \
             format=\"ascii\">{time}</DataArray>\n</FieldData>"
        );
        let _ = writeln!(
            a.xml,
            "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
            self.points.len(),
            verts.len(),
            self.lines.len(),
            self.polys.len()
        );
        a.xml
            .push_str("<PointData Scalars=\"tension\" Vectors=\"velocity\">\n");
        a.floats("tension", 1, self.tension.iter().copied());
        a.floats("radius", 1, self.radius.iter().copied());
        a.vectors("velocity", &self.velocity);
        a.ints("id", self.id.iter().copied());
        a.floats("strain", 1, self.strain.iter().copied());
        a.ints("kind", self.kind.iter().copied());
        a.ints("thread", self.thread.iter().copied());
        a.ints("element", self.element.iter().copied());
        a.ints("captured", self.captured.iter().copied());
        a.vectors("contact_force", &self.contact_force);
        a.xml.push_str("</PointData>\n<Points>\n");
        a.vectors("Points", &self.points);
        a.xml.push_str("</Points>\n");
        a.cells("Verts", &verts);
        a.cells("Lines", &self.lines);
        a.cells("Polys", &self.polys);
        a.finish()
    }
}
