//! Scenes: the serde schema ([`schema`]), RON loading with line/column errors ([`load`]) and the
//! meaning checks that name a field path and its allowed range ([`validate()`]).

pub mod load;
pub mod schema;
pub mod validate;

pub use load::{
    SceneError, load_scene_file, load_validated, parse_ron, parse_scene, parse_validated,
};
pub use schema::*;
pub use validate::{ValidatedScene, ValidationError, validate};
