//! Scene → hecs world. Threads become node, gradient and element entities; supports and loads
//! become components on the nodes they name, and so do bullets (lumped masses).

use crate::components::*;
use crate::math::Vec3;
use crate::scene::{Scene, SupportKind};
use hecs::{Entity, World};
use std::collections::HashMap;

/// Grid (m) on which node positions of different threads are matched into knots.
const KNOT_GRID: f64 = 1e-9;

/// Spawn the entities of `scene` (assumed validated). Nodes of different threads at the same
/// position (to [`KNOT_GRID`]) become one knot: one position entity shared by the threads, each
/// thread keeping its own gradient there (PHYSICS.md §1).
pub fn build_world(scene: &Scene) -> World {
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
    };
    let mut threads = Vec::with_capacity(scene.threads.len());
    for (index, spec) in scene.threads.iter().enumerate() {
        let n = spec.elements;
        let span = spec.end - spec.start;
        let tangent = span.normalize();
        let nodes: Vec<_> = (0..=n)
            .map(|k| {
                let x = spec.start + span * (k as f64 / n as f64);
                let key = (x / KNOT_GRID).round().as_i64vec3().to_array();
                match knots.get(&key) {
                    Some(&(owner, e)) if owner != index => e,
                    _ => {
                        let e = world.spawn((Position(x), Velocity(spec.velocity)));
                        knots.insert(key, (index, e));
                        e
                    }
                }
            })
            .collect();
        let gradients: Vec<_> = (0..=n)
            .map(|_| world.spawn((Gradient(tangent), GradientRate(Vec3::ZERO))))
            .collect();
        let length = span.length() / n as f64;
        let elements = (0..n)
            .map(|k| {
                world.spawn((Cable {
                    slots: [nodes[k], gradients[k], nodes[k + 1], gradients[k + 1]],
                    length,
                    section,
                },))
            })
            .collect();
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
        if s.kind == SupportKind::Clamped {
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
    for b in &scene.bullets {
        let node = threads[b.at.thread].nodes[b.at.node];
        let mass = world.get::<&Bullet>(node).map(|x| x.mass).unwrap_or(0.0) + b.mass;
        world
            .insert_one(node, Bullet { mass })
            .expect("spawned above");
    }
    for th in threads {
        world.spawn((th,));
    }
    world
}
