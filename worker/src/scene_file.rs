//! Scene fingerprints and the exported scene file (`tactbench-scene`, version 1).
//!
//! The fingerprint is FNV-1a 64 over a canonical byte form: a tag, the dimension, the
//! sides, the boundary, start, goal, and the blocked bits of the box in index order
//! (axis 0 fastest), packed eight to a byte. Changing a generator changes fingerprints,
//! which tests pin.

use crate::rng::fnv1a;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use tactbench_schemas::scene::{check_dim, check_point, check_sides, format_list};
use tactbench_schemas::{Boundary, SpecError};

/// The 16-hex-digit fingerprint of a scene.
pub fn fingerprint(scene: &Scene) -> String {
    let frame = scene.frame();
    let mut hash = fnv1a(0xcbf2_9ce4_8422_2325, b"tactbench-scene-v1");
    hash = fnv1a(hash, &(frame.dim() as u32).to_le_bytes());
    for &side in frame.sides() {
        hash = fnv1a(hash, &side.to_le_bytes());
    }
    hash = fnv1a(hash, scene.boundary().as_str().as_bytes());
    for point in [
        scene.box_point(scene.start()),
        scene.box_point(scene.goal()),
    ] {
        for c in point {
            hash = fnv1a(hash, &c.to_le_bytes());
        }
    }
    let mut byte = 0u8;
    let mut filled = 0;
    for cube in frame.box_indices() {
        byte |= u8::from(scene.is_blocked(cube)) << filled;
        filled += 1;
        if filled == 8 {
            hash = fnv1a(hash, &[byte]);
            byte = 0;
            filled = 0;
        }
    }
    if filled > 0 {
        hash = fnv1a(hash, &[byte]);
    }
    format!("{hash:016x}")
}

/// The JSON form of an exported scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub format: String,
    pub version: u32,
    pub dim: u32,
    pub sides: Vec<u32>,
    pub boundary: Boundary,
    pub start: Vec<u32>,
    pub goal: Vec<u32>,
    pub blocked: Vec<Vec<u32>>,
    pub fingerprint: String,
}

pub const FORMAT: &str = "tactbench-scene";
pub const VERSION: u32 = 1;

impl SceneFile {
    pub fn from_scene(scene: &Scene) -> Self {
        let frame = scene.frame();
        SceneFile {
            format: FORMAT.into(),
            version: VERSION,
            dim: frame.dim() as u32,
            sides: frame.sides().to_vec(),
            boundary: scene.boundary(),
            start: scene.box_point(scene.start()),
            goal: scene.box_point(scene.goal()),
            blocked: frame
                .box_indices()
                .filter(|&c| scene.is_blocked(c))
                .map(|c| scene.box_point(c))
                .collect(),
            fingerprint: fingerprint(scene),
        }
    }

    /// Rebuilds the scene, checking every field and that the fingerprint matches.
    pub fn to_scene(&self) -> Result<Scene, SceneFileError> {
        if self.format != FORMAT {
            return Err(format!("format = {:?}: expected {FORMAT:?}", self.format).into());
        }
        if self.version != VERSION {
            return Err(format!(
                "version = {}: this tactbench reads version {VERSION}",
                self.version
            )
            .into());
        }
        check_dim(self.dim)?;
        check_sides(self.dim, &self.sides)?;
        let mut scene = Scene::empty(&self.sides, self.boundary, &self.start, &self.goal)?;
        for (i, cube) in self.blocked.iter().enumerate() {
            check_point(&format!("blocked[{i}]"), cube, &self.sides)?;
            let index = scene.frame().index_of_box_point(cube);
            scene.set_blocked(index, true);
        }
        for (field, point) in [("start", &self.start), ("goal", &self.goal)] {
            if scene.is_blocked(scene.frame().index_of_box_point(point)) {
                return Err(format!("{field} = {}: is a blocked cube", format_list(point)).into());
            }
        }
        let actual = fingerprint(&scene);
        if actual != self.fingerprint {
            return Err(format!(
                "fingerprint = {}: the cubes give {actual}; the file is damaged or edited",
                self.fingerprint
            )
            .into());
        }
        Ok(scene)
    }
}

/// Why an exported scene file was refused: the field and what is wrong with it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct SceneFileError(pub String);

impl From<String> for SceneFileError {
    fn from(reason: String) -> Self {
        SceneFileError(reason)
    }
}

impl From<SpecError> for SceneFileError {
    fn from(error: SpecError) -> Self {
        SceneFileError(error.to_string())
    }
}

impl From<serde_json::Error> for SceneFileError {
    fn from(error: serde_json::Error) -> Self {
        SceneFileError(error.to_string())
    }
}

/// Reads an exported scene from JSON text.
pub fn parse(text: &str) -> Result<Scene, SceneFileError> {
    let file: SceneFile = serde_json::from_str(text)?;
    file.to_scene()
}
