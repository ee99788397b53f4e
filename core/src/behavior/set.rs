//! Behavior-set manifests: a JSON list of clips with a category and parameters, each clip either
//! synthesised ([`crate::behavior::synth::Spec`]) or read from a motion file next to the manifest.
//!
//! ```json
//! {
//!   "name": "my-set",
//!   "description": "optional",
//!   "frameRate": 60,
//!   "clips": [
//!     { "name": "walk", "category": "locomotion", "synth": { "kind": "locomotion", "speed": 1.3 } },
//!     { "name": "mocap_jog", "category": "locomotion", "file": "clips/jog.bvh",
//!       "params": { "speed": 2.5, "turnRate": 0 } },
//!     { "name": "dance: Take 2", "category": "other", "file": "dance.fbx", "clip": "Take 2" }
//!   ]
//! }
//! ```
//!
//! Categories: `locomotion`, `idle`, `gesture`, `head`, `reach`, `other`. `params` describe the
//! clip (speed in m/s, turn rate in degrees/s) for blending and for tests; synthesised clips
//! take them from their spec. `file` is a relative path inside the manifest's folder (no `..`,
//! no absolute paths, no URI schemes); `clip` picks one animation of a file that holds several. The library only parses: reading files is the caller's.

use serde::{Deserialize, Serialize};

use crate::behavior::synth::{Spec, SpecError};

/// What kind of behavior a clip is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Category {
    /// Walking, jogging, running, turning, strafing, starting, stopping.
    Locomotion,
    /// Standing idles.
    Idle,
    /// Arm and hand gestures.
    Gesture,
    /// Head nods, shakes, tilts.
    Head,
    /// Reaching and touching.
    Reach,
    /// Anything else.
    Other,
}

/// Descriptive parameters of a clip.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct Params {
    /// Travel speed, m/s.
    pub speed: Option<f32>,
    /// Turn rate, degrees per second (positive turns left).
    pub turn_rate: Option<f32>,
}

/// One clip of a set.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct Entry {
    /// Clip name (unique in the set).
    pub name: String,
    /// Category.
    pub category: Category,
    /// Descriptive parameters.
    #[serde(default)]
    pub params: Params,
    /// Synthesised clip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synth: Option<Spec>,
    /// Motion file relative to the manifest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The animation's name in the file, when the file holds several (default: its first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip: Option<String>,
}

/// Where an entry's motion comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source<'a> {
    /// Synthesised on the canonical skeleton.
    Synth(&'a Spec),
    /// A file relative to the manifest's folder (already checked to stay inside it).
    File(&'a str),
}

impl Entry {
    /// The entry's source.
    #[must_use]
    pub fn source(&self) -> Source<'_> {
        match (&self.synth, &self.file) {
            (Some(s), _) => Source::Synth(s),
            (None, Some(f)) => Source::File(f),
            // `parse` rejects entries with neither.
            (None, None) => Source::File(""),
        }
    }

    /// Speed (m/s) and turn rate (degrees/s): the params, else the synth spec's.
    #[must_use]
    pub fn speed_and_turn(&self) -> (f32, f32) {
        let (s, t) = self.synth.map_or((0.0, 0.0), |s| s.speed_and_turn());
        (self.params.speed.unwrap_or(s), self.params.turn_rate.unwrap_or(t))
    }
}

/// A behavior set.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct Manifest {
    /// Set name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Frame rate of synthesised clips.
    #[serde(default = "default_rate")]
    pub frame_rate: f32,
    /// The clips.
    pub clips: Vec<Entry>,
}

fn default_rate() -> f32 {
    60.0
}

/// Why a manifest was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManifestError {
    /// Not valid JSON, or not the manifest schema.
    #[error("line {line}, column {column}: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// An entry is invalid.
    #[error("clip #{index} ({name:?}): {message}")]
    Entry {
        /// 0-based entry index.
        index: usize,
        /// Entry name.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A set-level value is invalid.
    #[error("{0}")]
    Set(String),
}

/// Largest manifest accepted (bytes).
pub const MAX_MANIFEST_BYTES: usize = 4 << 20;

/// Parses and validates a manifest.
pub fn parse(bytes: &[u8]) -> Result<Manifest, ManifestError> {
    if bytes.len() > MAX_MANIFEST_BYTES {
        return Err(ManifestError::Set(format!(
            "the manifest is {} bytes; at most {MAX_MANIFEST_BYTES} are accepted",
            bytes.len()
        )));
    }
    let m: Manifest = serde_json::from_slice(bytes).map_err(|e| ManifestError::Syntax {
        line: e.line(),
        column: e.column(),
        message: e.to_string().split(" at line").next().unwrap_or_default().to_string(),
    })?;
    if !(m.frame_rate.is_finite() && (1.0..=1000.0).contains(&m.frame_rate)) {
        return Err(ManifestError::Set(format!("frameRate {} is outside 1..=1000", m.frame_rate)));
    }
    if m.clips.is_empty() {
        return Err(ManifestError::Set("the set has no clips".into()));
    }
    let mut seen = std::collections::HashSet::new();
    for (index, e) in m.clips.iter().enumerate() {
        let fail = |message: String| ManifestError::Entry { index, name: e.name.clone(), message };
        if e.name.trim().is_empty() {
            return Err(fail("the name is empty".into()));
        }
        if !seen.insert(e.name.as_str()) {
            return Err(fail("another clip has the same name".into()));
        }
        match (&e.synth, &e.file) {
            (Some(_), Some(_)) => return Err(fail("give either \"synth\" or \"file\", not both".into())),
            (None, None) => return Err(fail("give \"synth\" or \"file\"".into())),
            (Some(s), None) => s.validate().map_err(|err: SpecError| fail(err.to_string()))?,
            (None, Some(f)) => check_relative(f).map_err(fail)?,
        }
        if e.clip.is_some() && e.file.is_none() {
            return Err(fail("\"clip\" names an animation in a \"file\"; this clip has none".into()));
        }
        for (field, v) in [("params.speed", e.params.speed), ("params.turnRate", e.params.turn_rate)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(fail(format!("{field} is not a finite number")));
            }
        }
    }
    Ok(m)
}

/// A file reference must stay inside the manifest's folder.
fn check_relative(path: &str) -> Result<(), String> {
    let bad = |why: &str| Err(format!("file {path:?}: {why}"));
    if path.trim().is_empty() {
        return bad("empty path");
    }
    if path.contains("://") || path.starts_with("data:") || path.contains(':') {
        return bad("URI schemes and drive letters are not allowed; use a path relative to the manifest");
    }
    if path.starts_with('/') || path.starts_with('\\') {
        return bad("absolute paths are not allowed; use a path relative to the manifest");
    }
    if path.split(['/', '\\']).any(|c| c == "..") {
        return bad("\"..\" would leave the manifest's folder");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"{"name":"t","clips":[
        {"name":"walk","category":"locomotion","synth":{"kind":"locomotion","speed":1.3,"turnRate":30}},
        {"name":"mine","category":"gesture","file":"clips/wave.bvh","params":{"speed":0}}]}"#;

    #[test]
    fn parses_entries() {
        let m = parse(OK.as_bytes()).unwrap();
        assert_eq!(m.frame_rate, 60.0);
        assert_eq!(m.clips[0].speed_and_turn(), (1.3, 30.0));
        assert_eq!(m.clips[1].source(), Source::File("clips/wave.bvh"));
    }

    #[test]
    fn rejects_bad_manifests() {
        let err = |s: &str| parse(s.as_bytes()).unwrap_err().to_string();
        assert!(
            err("{\"name\":\"t\",\n \"clips\": [}").starts_with("line 2"),
            "{}",
            err("{\"name\":\"t\",\n \"clips\": [}")
        );
        let e = err(r#"{"name":"t","clips":[{"name":"a","category":"idle","file":"../x.bvh"}]}"#);
        assert!(e.contains("clip #0") && e.contains(".."), "{e}");
        let e = err(r#"{"name":"t","clips":[{"name":"a","category":"idle","file":"/etc/passwd"}]}"#);
        assert!(e.contains("absolute"), "{e}");
        let e = err(r#"{"name":"t","clips":[{"name":"a","category":"idle","file":"http://x/y.bvh"}]}"#);
        assert!(e.contains("URI"), "{e}");
        let e = err(r#"{"name":"t","clips":[{"name":"a","category":"idle"}]}"#);
        assert!(e.contains("give"), "{e}");
        let e = err(
            r#"{"name":"t","clips":[{"name":"a","category":"locomotion","synth":{"kind":"locomotion","speed":90}}]}"#,
        );
        assert!(e.contains("speed = 90"), "{e}");
        let e = err(r#"{"name":"t","clips":[{"name":"a","category":"dance","synth":{"kind":"idle","duration":3}}]}"#);
        assert!(e.contains("dance"), "{e}");
        let e = err(
            r#"{"name":"t","frameRate":0,"clips":[{"name":"a","category":"idle","synth":{"kind":"idle","duration":3}}]}"#,
        );
        assert!(e.contains("frameRate"), "{e}");
    }
}
