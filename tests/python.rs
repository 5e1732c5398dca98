//! The Python package (`python/`): built with maturin into a virtual environment under
//! `target/`, then its pytest suite (`python/tests`) run against it. The environment gets
//! maturin, numpy, pandas and pytest from PyPI the first time (pip's cache after that); the package is
//! rebuilt every time, so the suite tests this tree's code.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(what: &str, cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{text}",
        out.status
    );
    text
}

#[test]
fn the_python_package_passes_its_suite() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let env = target.join("pyenv");
    let bin = env.join("bin");
    if !bin.join("python").exists() {
        run(
            "creating the virtual environment (python3 -m venv)",
            Command::new("python3").args(["-m", "venv"]).arg(&env),
        );
    }
    let python = bin.join("python");
    run(
        "installing maturin, numpy, pandas and pytest",
        Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "maturin>=1.5,<2",
            "numpy",
            "pandas",
            "pytest",
        ]),
    );
    let wheels = target.join("wheels").join(std::process::id().to_string());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    run(
        "building the package (maturin build --release)",
        Command::new(bin.join("maturin"))
            .args(["build", "--release", "--quiet", "--manifest-path"])
            .arg(root.join("python").join("Cargo.toml"))
            .arg("--out")
            .arg(&wheels)
            .env("VIRTUAL_ENV", &env)
            .env("PATH", &path),
    );
    let wheel = std::fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .expect("maturin wrote a wheel");
    run(
        "installing the wheel",
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(["--force-reinstall", "--no-deps"])
            .arg(&wheel),
    );
    std::fs::remove_dir_all(&wheels).unwrap();
    // From a folder outside the source tree, so `import snare` is the installed package.
    let report = run(
        "the Python suite (pytest python/tests)",
        Command::new(&python)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root.join("python").join("tests"))
            .current_dir(&target),
    );
    println!("{report}");
}
