//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// A fresh, empty scratch folder for test `name` of this process.
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("snare-test-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
