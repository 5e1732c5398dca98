//! Scene → hecs world. Threads (straight ones and a net's, as [`ThreadLayout`]s) become node,
//! gradient and element entities; supports and loads become components on the nodes they name,
//! and so do bullets (lumped masses). A tether's chaser is a position entity of its own.

use crate::body::BodyInit;
use crate::components::*;
use crate::drawstring::Drawstring;
use crate::math::{Real, Vec3};
use crate::net::{ThreadLayout, centre, corner_heading, corner_points, net_layout, rim};
use crate::scene::{
    BulletSpec, Rings, Scene, SupportKind, TetherKnot, ThreadKind, ValidatedScene, WinchTrigger,
};
use crate::spring::Spring;
use crate::tether::Tether;
use hecs::{Entity, World};
use std::collections::HashMap;

/// Grid (m) on which node positions of different threads are matched into knots.
const KNOT_GRID: f64 = 1e-9;

/// The knot a node with design point `reference` belongs to: nodes of different threads with
/// one key are one knot.
pub fn knot_key(reference: Vec3) -> [i64; 3] {
    (reference / KNOT_GRID).round().as_i64vec3().to_array()
}

/// Spawn the entities of a validated scene. Nodes of different threads at the same
/// *reference* point (to `KNOT_GRID`, 1e-9 m) become one knot: one position entity shared by the threads, each
/// thread keeping its own gradient there (docs/theory.md §1).
pub fn build_world(validated: &ValidatedScene) -> World {
    let scene = validated.scene();
    let mut world = World::new();
    let mut knots: HashMap<[i64; 3], (usize, Entity)> = HashMap::new();
    let props = scene.thread.section.properties();
    let section = CableSection {
        ea: props.ea,
        ei: props.ei,
        rho_a: props.rho_a,
        radius: props.radius,
        damping: scene.thread.damping,
        axial: scene.thread.axial,
        bending: scene.thread.bending,
        axial_integration: scene.thread.axial_integration,
        axial_strain: scene.thread.axial_strain,
    };
    let (layouts, net_bullets) = layouts(scene);
    let mut threads = Vec::with_capacity(layouts.len());
    for (index, layout) in layouts.iter().enumerate() {
        let nodes: Vec<_> = layout
            .nodes
            .iter()
            .map(|n| {
                let key = knot_key(n.reference);
                match knots.get(&key) {
                    Some(&(owner, e)) if owner != index => e,
                    _ => {
                        let e = world.spawn((
                            Position(n.position),
                            Velocity(n.velocity),
                            Reference(n.reference),
                        ));
                        knots.insert(key, (index, e));
                        e
                    }
                }
            })
            .collect();
        let (gradients, elements) = match scene.thread.model {
            ThreadKind::Ancf => {
                let gradients: Vec<_> = layout
                    .nodes
                    .iter()
                    .map(|n| {
                        world.spawn((
                            Gradient(n.gradient),
                            GradientRate(Vec3::ZERO),
                            Reference(n.tangent),
                        ))
                    })
                    .collect();
                let elements = (0..nodes.len() - 1)
                    .map(|k| {
                        world.spawn((Cable {
                            slots: [nodes[k], gradients[k], nodes[k + 1], gradients[k + 1]],
                            length: layout.rest_length,
                            section,
                        },))
                    })
                    .collect();
                (gradients, elements)
            }
            ThreadKind::MassSpring => {
                let spring = Spring {
                    rest: layout.rest_length,
                    ea: section.ea,
                    damping: section.damping,
                    axial: section.axial,
                };
                let elements = nodes
                    .windows(2)
                    .map(|w| {
                        world.spawn((SpringLink {
                            ends: [w[0], w[1]],
                            spring,
                            rho_a: section.rho_a,
                        },))
                    })
                    .collect();
                (vec![], elements)
            }
        };
        threads.push(Thread {
            index,
            nodes,
            gradients,
            elements,
        });
    }
    for s in &scene.supports {
        let th = &threads[s.at.thread];
        world
            .insert_one(th.nodes[s.at.node], Fixed)
            .expect("spawned above");
        if s.kind == SupportKind::Clamped && !th.gradients.is_empty() {
            world
                .insert_one(th.gradients[s.at.node], Fixed)
                .expect("spawned above");
        }
    }
    for l in &scene.loads {
        let node = threads[l.at.thread].nodes[l.at.node];
        let total = world
            .get::<&PointLoad>(node)
            .map(|p| p.0)
            .unwrap_or(Vec3::ZERO)
            + l.force;
        world
            .insert_one(node, PointLoad(total))
            .expect("spawned above");
    }
    for b in scene.bullets.iter().chain(&net_bullets) {
        let node = threads[b.at.thread].nodes[b.at.node];
        let mass = world.get::<&Bullet>(node).map(|x| x.mass).unwrap_or(0.0) + b.mass;
        world
            .insert_one(node, Bullet { mass })
            .expect("spawned above");
    }
    // Corner units: each net bullet's thruster along its corner's heading.
    if let Some((net, thrust)) = (scene.net.as_ref()).and_then(|n| Some((n, n.bullets?.thrust?))) {
        for (b, (u, w)) in net_bullets.iter().zip(corner_points(net)) {
            let node = threads[b.at.thread].nodes[b.at.node];
            let thruster = Thruster {
                force: corner_heading(net, u, w, thrust.angle_deg) * thrust.force,
                start: thrust.start,
                stop: thrust.start + thrust.duration,
                on: true,
            };
            world.insert_one(node, thruster).expect("spawned above");
        }
    }
    if let Some(d) = &scene.drawstring {
        let refs = match &d.rings {
            Rings::Rim => rim(
                scene.net.as_ref().expect("validated: a rim needs a net"),
                scene.threads.len(),
            ),
            Rings::Nodes(nodes) => nodes.clone(),
        };
        let rings = refs
            .iter()
            .map(|r| threads[r.thread].nodes[r.node])
            .collect();
        let string = Drawstring {
            ea: d.ea,
            closed_length: d.closed_length,
            pull: d.pull,
            // A winch an event starts waits until the run sees it (`snare_systems::trigger`).
            start: match d.trigger {
                WinchTrigger::Time => d.start,
                _ => Real::INFINITY,
            },
            ramp: d.ramp,
        };
        world.spawn((DrawstringLoop { rings, string },));
    }
    if let Some(t) = &scene.tether {
        let knot = match t.knot {
            TetherKnot::Centre => centre(
                scene.net.as_ref().expect("validated: centre needs a net"),
                scene.threads.len(),
            )
            .expect("validated: the net has a centre knot"),
            TetherKnot::Node(at) => at,
        };
        let x = t.chaser.position;
        let chaser = world.spawn((
            Position(x),
            Velocity(t.chaser.velocity),
            Reference(x),
            Chaser {
                mass: t.chaser.mass.unwrap_or(0.0),
            },
        ));
        if t.chaser.mass.is_none() {
            world.insert_one(chaser, Fixed).expect("spawned above");
        }
        let tether = Tether {
            ea: t.ea,
            paid_out: t.paid_out,
            brake: t.brake.unwrap_or(Real::INFINITY),
            rate: t.rate,
            start: t.start,
        };
        world.spawn((TetherLine {
            ends: [chaser, threads[knot.thread].nodes[knot.node]],
            tether,
        },));
    }
    for th in threads {
        world.spawn((th,));
    }
    let bodies = (scene.rigid.iter()).flat_map(|r| &r.bodies);
    for (index, spec) in bodies.enumerate() {
        let b = BodyInit::new(spec).expect("validation refused degenerate bodies");
        world.spawn((
            Position(b.center),
            Velocity(b.velocity),
            Body {
                index,
                shape: spec.shape.clone(),
                mass: b.mass,
                inertia: b.inertia,
                frame: b.frame,
                rotation: b.rotation,
                momentum: b.momentum,
            },
        ));
    }
    for (index, p) in validated.cloud().iter().enumerate() {
        world.spawn((
            Position(p.position),
            Velocity(p.velocity),
            Reference(p.position),
            Particle {
                index,
                id: p.id,
                radius: p.radius,
                mass: p.mass,
            },
        ));
    }
    world
}

/// Every thread of `scene` as a layout (the straight threads, then the net's), and the net's
/// corner bullets.
pub fn layouts(scene: &Scene) -> (Vec<ThreadLayout>, Vec<BulletSpec>) {
    let mut out: Vec<ThreadLayout> = scene.threads.iter().map(ThreadLayout::straight).collect();
    let mut bullets = vec![];
    if let Some(spec) = &scene.net {
        let net = net_layout(spec, out.len());
        if let Some(b) = spec.bullets {
            bullets = net
                .corners
                .iter()
                .map(|&at| BulletSpec { at, mass: b.mass })
                .collect();
        }
        out.extend(net.threads);
    }
    (out, bullets)
}
