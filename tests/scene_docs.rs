//! docs/scenes.md cannot drift from the schema: every field name a fully populated scene
//! serializes must appear in it as `name`.

use snare::engine::scene::parse_scene;

#[test]
fn every_schema_field_is_documented() {
    let doc = std::fs::read_to_string("docs/scenes.md").unwrap();
    let mut names = std::collections::BTreeSet::new();
    for file in [
        "scenes/paper_capture.ron",
        "scenes/cantilever.ron",
        "scenes/pendulum.ron",
        "scenes/paper_capture_closing.ron",
        "scenes/paper_capture_corner_units.ron",
        "scenes/paper_capture_tether.ron",
        "scenes/net_drape.ron",
        "scenes/net_cylinder.ron",
    ] {
        let text = std::fs::read_to_string(file).unwrap();
        let scene = parse_scene(&text, file).unwrap();
        // RON writes every field of every struct, defaults included.
        let ron = ron::ser::to_string(&scene).unwrap();
        let bytes = ron.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            if bytes[i].is_ascii_alphabetic() || bytes[i] == b'_' {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                if bytes.get(i) == Some(&b':') {
                    names.insert(ron[start..i].to_string());
                }
            } else {
                i += 1;
            }
        }
    }
    assert!(names.len() > 30, "{names:?}");
    let missing: Vec<_> = names
        .iter()
        .filter(|n| !doc.contains(&format!("`{n}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "fields missing from docs/scenes.md: {missing:?}"
    );
}
