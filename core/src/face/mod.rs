//! The face: what a character's face can do, found automatically, in one canonical set.
//!
//! The paper stops at the face (§5.4): lip sync and expressions need FACS poses and mouth shapes
//! an artist made by hand. Most characters artists bring today already carry a standard face:
//! VRM expression presets, the ARKit blendshapes, the Oculus visemes, VRoid's `Fcl_` shapes, or
//! at least a jaw joint. This module recognises them the way [`crate::mapping`] recognises bones:
//!
//! ```text
//! Imported (glTF JSON: morph target names, VRM expressions) + JointMap (jaw)
//!   -> sources::FaceSources   what the file has, morph targets grouped by name
//!   -> map::auto_face_map     one FaceEntry per canonical shape: its morph binds (or the jaw),
//!                             a confidence, the reason and a runner-up
//!
//! speech::Utterance (phonemes and words with their times, from a synthesiser)
//!   -> speech::viseme_curves  canonical viseme weights over time, coarticulated; add_blinks
//!   -> animate::animate       the character's own morph weights (io::gltf::MorphWeights) and
//!                             jaw opening through its face map; jaw_poses for the skeleton
//! ```
//!
//! The canonical set ([`FACE_SHAPES`]) is the Oculus viseme set (15 mouth shapes), blinks, the
//! five VRM emotions, jaw open and the four look directions. Shapes a character lacks are
//! approximated from those it has (a consonant viseme from the vowels, a vowel from the jaw)
//! with a lower confidence, and said to be so.

pub mod animate;
pub mod map;
pub mod sources;
pub mod speech;

pub use map::{FaceEntry, FaceMap, auto_face_map};
pub use sources::{Expression, FaceSources, MorphBind, MorphTarget};

/// The group a canonical face shape belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceGroup {
    /// A mouth shape for speech (the Oculus set).
    Viseme,
    /// Eyelids.
    Blink,
    /// A whole-face emotion (the VRM presets).
    Emotion,
    /// The jaw.
    Jaw,
    /// Eye direction.
    Look,
}

impl FaceGroup {
    /// Lower-case name, as written in JSON.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Viseme => "viseme",
            Self::Blink => "blink",
            Self::Emotion => "emotion",
            Self::Jaw => "jaw",
            Self::Look => "look",
        }
    }
}

/// One shape of the canonical face set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaceShape {
    /// Canonical name (Oculus viseme names; VRM 1.0 preset names elsewhere).
    pub name: &'static str,
    /// Its group.
    pub group: FaceGroup,
    /// The phonemes (visemes) or what the shape shows.
    pub about: &'static str,
}

const fn shape(name: &'static str, group: FaceGroup, about: &'static str) -> FaceShape {
    FaceShape { name, group, about }
}

/// The canonical face set, in order.
pub const FACE_SHAPES: &[FaceShape] = &[
    shape("sil", FaceGroup::Viseme, "silence: the rest face"),
    shape("PP", FaceGroup::Viseme, "p, b, m: lips pressed"),
    shape("FF", FaceGroup::Viseme, "f, v: lower lip to the teeth"),
    shape("TH", FaceGroup::Viseme, "th: tongue between the teeth"),
    shape("DD", FaceGroup::Viseme, "t, d"),
    shape("kk", FaceGroup::Viseme, "k, g"),
    shape("CH", FaceGroup::Viseme, "ch, j, sh"),
    shape("SS", FaceGroup::Viseme, "s, z"),
    shape("nn", FaceGroup::Viseme, "n, l"),
    shape("RR", FaceGroup::Viseme, "r"),
    shape("aa", FaceGroup::Viseme, "a as in car"),
    shape("E", FaceGroup::Viseme, "e as in bed"),
    shape("I", FaceGroup::Viseme, "i as in tip"),
    shape("O", FaceGroup::Viseme, "o as in toe"),
    shape("U", FaceGroup::Viseme, "u as in book"),
    shape("blink", FaceGroup::Blink, "both eyes closed"),
    shape("blinkLeft", FaceGroup::Blink, "the character's left eye closed"),
    shape("blinkRight", FaceGroup::Blink, "the character's right eye closed"),
    shape("happy", FaceGroup::Emotion, "joy, a smile"),
    shape("angry", FaceGroup::Emotion, "anger"),
    shape("sad", FaceGroup::Emotion, "sorrow"),
    shape("relaxed", FaceGroup::Emotion, "calm, content"),
    shape("surprised", FaceGroup::Emotion, "surprise"),
    shape("jawOpen", FaceGroup::Jaw, "the mouth opened by the jaw"),
    shape("lookUp", FaceGroup::Look, "eyes up"),
    shape("lookDown", FaceGroup::Look, "eyes down"),
    shape("lookLeft", FaceGroup::Look, "eyes to the character's left"),
    shape("lookRight", FaceGroup::Look, "eyes to the character's right"),
];

/// What a character offers a face and its face map: the automatic one with the entries set by
/// hand in `map` ([`crate::mapping::JointMap::face`]) over it.
#[must_use]
pub fn face_map_of(imported: &crate::Imported, map: &crate::mapping::JointMap) -> (FaceSources, FaceMap) {
    let sources = FaceSources::from_imported(imported, map);
    let mut face = auto_face_map(&sources);
    map::apply_overrides(&mut face, &sources, &map.face);
    (sources, face)
}

/// The canonical shape of a name (exact).
#[must_use]
pub fn face_shape(name: &str) -> Option<&'static FaceShape> {
    FACE_SHAPES.iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_has_fifteen_visemes_and_unique_names() {
        assert_eq!(FACE_SHAPES.iter().filter(|s| s.group == FaceGroup::Viseme).count(), 15);
        for (i, a) in FACE_SHAPES.iter().enumerate() {
            assert!(FACE_SHAPES[i + 1..].iter().all(|b| b.name != a.name), "{} twice", a.name);
            assert_eq!(face_shape(a.name), Some(a));
        }
    }
}
