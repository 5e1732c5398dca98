//! Mesh files for rigid bodies' shapes (docs/rigid.md): a Wavefront OBJ or STL file's
//! vertices, reduced to those of their convex hull, the shape a body of that mesh takes.

use crate::math::{Real, Vec3};
use std::path::Path;

/// The largest mesh file read (bytes): a debris model of a million triangles is ~50 MB of
/// binary STL.
pub const MAX_MESH_BYTES: u64 = 256 << 20;

/// The most vertices a body's hull may have (as for a `convex_hull` shape's points).
pub const MAX_HULL_POINTS: usize = 1000;

/// How far a vertex may be from the file's origin (m, each coordinate, after `scale`: as for a
/// `convex_hull` shape's points).
pub const MAX_EXTENT: Real = 100.0;

/// The vertices of the convex hull of the mesh file at `path`, its coordinates times `scale`:
/// Wavefront OBJ (`.obj`: every object's vertex positions) or STL (`.stl`, ASCII or binary),
/// by the file's extension. The error says why, in words that follow the file's name.
pub fn hull_points(path: &str, scale: Real) -> Result<Vec<Vec3>, String> {
    let size = std::fs::metadata(path).map_err(|e| e.to_string())?.len();
    if size > MAX_MESH_BYTES {
        return Err(format!(
            "{size} bytes, above the {MAX_MESH_BYTES} snare reads from a mesh file"
        ));
    }
    let extension = Path::new(path).extension().and_then(|e| e.to_str());
    let vertices: Vec<Vec3> = match extension.map(str::to_ascii_lowercase).as_deref() {
        Some("obj") => {
            let (models, _materials) = tobj::load_obj(path, &tobj::LoadOptions::default())
                .map_err(|e| format!("not a Wavefront OBJ file ({e})"))?;
            (models.iter())
                .flat_map(|m| m.mesh.positions.chunks_exact(3))
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect()
        }
        Some("stl") => {
            let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
            let mesh = stl_io::read_stl(&mut file).map_err(|e| format!("not an STL file ({e})"))?;
            (mesh.vertices.iter())
                .map(|v| Vec3::new(v[0].into(), v[1].into(), v[2].into()))
                .collect()
        }
        _ => return Err("a mesh file must be .obj (Wavefront) or .stl".into()),
    };
    let vertices: Vec<Vec3> = vertices.into_iter().map(|v| v * scale).collect();
    if let Some(bad) = vertices.iter().find(|v| !v.is_finite()) {
        return Err(format!("a vertex is not finite: {bad}"));
    }
    if let Some(far) = vertices.iter().find(|v| v.abs().max_element() > MAX_EXTENT) {
        return Err(format!(
            "a vertex at {far} m is beyond ±{MAX_EXTENT} m of the file's origin (`scale` turns \
             the file's units into metres)"
        ));
    }
    if vertices.len() < 4 {
        return Err(format!(
            "{} vertices in faces; a body needs at least 4, not all in one plane",
            vertices.len()
        ));
    }
    let flat =
        || "its vertices lie in one plane or on a line: their hull has no volume".to_string();
    let (hull, _) = parry3d_f64::transformation::try_convex_hull(&vertices).map_err(|_| flat())?;
    let shape = parry3d_f64::shape::SharedShape::convex_hull(&hull);
    if !shape.is_some_and(|s| crate::body::solid(&s.mass_properties(1.0))) {
        return Err(flat());
    }
    if hull.len() > MAX_HULL_POINTS {
        return Err(format!(
            "its convex hull has {} vertices, above the {MAX_HULL_POINTS} a body's hull may \
             have: simplify the mesh",
            hull.len()
        ));
    }
    Ok(hull)
}
