//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// A fresh, empty scratch folder for test `name` of this process.
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("snare-test-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The DEM benchmark's lattice (`benches/compare/dem_vs_liggghts.py`): `nx × ny × nz` spheres
/// 0.29 m apart (R = 0.15 m, so neighbours overlap by 0.01 m), 0.1 kg, the benchmark's
/// velocities, written as a CSV cloud into `dir` beside a scene (penalty 1e6 N/m, skin 0.05 m,
/// velocity Verlet at 1e-5 s for `steps` steps, one output sample); returns the scene's path.
/// (Used by `tests/dem.rs` and `benches/cloud.rs`; not every test crate uses every helper.)
#[allow(dead_code)]
pub fn dem_lattice(dir: &std::path::Path, [nx, ny, nz]: [usize; 3], steps: usize) -> PathBuf {
    let mut csv = String::from("id,x,y,z,vx,vy,vz,radius,mass\n");
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let id = (1 + i + nx * (j + ny * k)) as f64;
                let x = [i, j, k].map(|c| c as f64 * 0.29);
                let v = [12.9898, 78.233, 37.719].map(|a: f64| 2.0 * (a * id).sin());
                csv += &format!(
                    "{id},{},{},{},{},{},{},0.15,0.1\n",
                    x[0], x[1], x[2], v[0], v[1], v[2]
                );
            }
        }
    }
    std::fs::write(dir.join("cloud.csv"), csv).unwrap();
    let scene = dir.join("dem.ron");
    let text = format!(
        r#"Scene(
    name: "dem",
    debris: Some(DebrisSpec(cloud: csv(path: "cloud.csv"))),
    contact: ContactSpec(penalty: 1e6, margin: 0.05),
    solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: {}, output_every: {steps})),
)"#,
        steps as f64 * 1e-5
    );
    std::fs::write(&scene, text).unwrap();
    scene
}
