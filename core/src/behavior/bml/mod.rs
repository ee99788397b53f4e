//! A documented subset of BML 1.0 (the Behavior Markup Language), parsed and scheduled.
//!
//! ```xml
//! <bml id="greet">
//!   <gaze id="g1" target="0.5 1.6 2" influence="NECK" start="0"/>
//!   <head id="h1" lexeme="NOD" repeats="2" amount="0.5" start="g1:ready"/>
//!   <animation id="a1" name="wave" start="h1:end+0.2"/>
//!   <reach id="r1" target="cup" hand="RIGHT" start="a1:end"/>
//!   <pointing id="p1" target="-1 1.4 2" start="r1:relax"/>
//!   <locomotion id="l1" target="2 0 3" speed="1.2" start="p1:end"/>
//! </bml>
//! ```
//!
//! Elements: `gaze` (`target`, `influence` EYES|HEAD|NECK|CHEST|SPINE (default NECK),
//! `speed` scale), `head` (`lexeme` NOD|SHAKE|TILT, `repeats`, `amount` 0..1 of 30°),
//! `animation` (`name`: a clip of the behavior set), `reach` and `pointing` (`target`, `hand`
//! LEFT|RIGHT, default the nearer), `locomotion` (`target`, `speed` m/s; performed by the
//! stage's [`crate::behavior::locomotion::Walker`]), `gesture` (`lexeme` or `name`: a clip of
//! the behavior set, `lexeme="WAVE"` plays `wave`, as `animation` does) and `speech`
//! (`<speech id="s1"><text>Hello <sync id="w1"/>there</text></speech>`: the text is spoken by
//! the caller's synthesiser, whose word times place the marks, so `start="s1:w1"` starts a
//! behavior as the word after the mark begins), `faceLexeme` or `face` (`lexeme` SMILE, FROWN,
//! SAD, RELAXED, SURPRISED, RAISE_BROWS, BLINK, WINK_LEFT, WINK_RIGHT or a canonical face shape,
//! `amount` 0..1, `attack` and `release` seconds: the expression eases in and out on the
//! character's face map). Every element has
//! an `id` and may set its `start`, `ready`, `stroke`, `relax` or `end` sync point to seconds
//! (`1.5`) or to another behavior's sync point with an offset (`g1:ready`, `h1:end+0.2`,
//! `a1:start-0.5`) or a speech mark (`s1:w1+0.1`). A behavior with neither starts at 0. Targets are `x y z` points (world
//! metres) or names of scene objects the caller knows. Unknown elements or attributes, bad
//! values, unknown or circular references are errors with their line and column; nothing of a
//! script runs unless all of it schedules.
//!
//! Where it lives: the script's types here; `parse.rs` reads a script (elements, attributes,
//! values, references), `schedule.rs` resolves its sync points to seconds, `perform.rs` plays
//! it on a [`Stage`], frame by frame.

mod parse;
mod perform;
mod schedule;

use glam::Vec3;

pub use parse::parse;
pub use perform::perform;
pub use schedule::{schedule, schedule_with};

use crate::{
    behavior::controllers::{Body, GazeRange, HeadKind},
    math::Transform,
    skeleton::Skeleton,
};

/// The sync points of a behavior, in order.
pub const SYNC_POINTS: [&str; 5] = ["start", "ready", "stroke", "relax", "end"];

/// A parse or scheduling error, at a place in the script.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct BmlError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// What is wrong.
    pub message: String,
}

/// Where a behavior is aimed.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A world point, metres.
    Point(Vec3),
    /// A named scene object.
    Object(String),
}

/// What a behavior does.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// Look at a target.
    Gaze {
        /// The target.
        target: Target,
        /// Joints that take part.
        range: GazeRange,
        /// Speed scale.
        speed: f32,
    },
    /// Nod, shake or tilt.
    Head {
        /// Which.
        kind: HeadKind,
        /// Swings.
        repeats: f32,
        /// Peak angle, degrees.
        amount_deg: f32,
    },
    /// Play a clip of the behavior set.
    Animation {
        /// Clip name.
        name: String,
    },
    /// Put a hand on a target (`pointing`: toward it, arm extended).
    Reach {
        /// The target.
        target: Target,
        /// 0 left, 1 right, `None` the nearer hand.
        hand: Option<usize>,
        /// Pointing rather than touching.
        pointing: bool,
    },
    /// Walk to a target.
    Locomotion {
        /// Where to stop.
        target: Target,
        /// Metres per second.
        speed: f32,
    },
    /// Show a face shape (a canonical one of [`crate::face::FACE_SHAPES`]) at `amount`, easing in
    /// over `attack` seconds and out over `release`.
    Face {
        /// The canonical shape.
        shape: &'static str,
        /// Its weight while held, 0..1.
        amount: f32,
        /// Seconds to reach it.
        attack: f32,
        /// Seconds to let it go.
        release: f32,
    },
    /// Say a text (its words' times come from the synthesiser, through the scheduler's
    /// `word_start`).
    Speech {
        /// The text, without its marks.
        text: String,
        /// Each `<sync id=…/>` mark in the text and where the word after it starts in `text`,
        /// in characters (the text's length for a mark at the end).
        marks: Vec<(String, usize)>,
    },
}

/// A sync constraint.
#[derive(Clone, Debug, PartialEq)]
pub enum Sync {
    /// Seconds from the start of the script.
    At(f32),
    /// Another behavior's sync point plus an offset in seconds.
    Ref {
        /// Its id.
        id: String,
        /// Index into [`SYNC_POINTS`].
        point: usize,
        /// Seconds added.
        offset: f32,
    },
    /// A mark in a speech's text (the start of the word after it) plus an offset in seconds.
    Mark {
        /// The speech's id.
        id: String,
        /// The mark's id.
        mark: String,
        /// Seconds added.
        offset: f32,
    },
}

/// One parsed behavior.
#[derive(Clone, Debug, PartialEq)]
pub struct Behavior {
    /// Its `id`.
    pub id: String,
    /// What it does.
    pub kind: Kind,
    /// Constraints per sync point.
    pub sync: [Option<Sync>; 5],
    /// Where it is in the script.
    pub line: u32,
    /// Where it is in the script.
    pub column: u32,
}

/// A parsed script.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// The `bml` element's id.
    pub id: String,
    /// Its behaviors in document order.
    pub behaviors: Vec<Behavior>,
}

/// Largest script accepted, bytes.
pub const MAX_SCRIPT_BYTES: usize = 1 << 20;

/// A behavior with its sync points in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    /// Its id.
    pub id: String,
    /// What it does.
    pub kind: Kind,
    /// start, ready, stroke, relax, end (seconds).
    pub times: [f32; 5],
    /// Where it is in the script.
    pub line: u32,
    /// Where it is in the script.
    pub column: u32,
}

/// What a performance plays on: the character and where its poses come from.
pub struct Stage<'a> {
    /// The character, prepared for the controllers.
    pub body: &'a Body,
    /// Its skeleton.
    pub skeleton: &'a Skeleton,
    /// The pose before any behavior at `t` seconds (an idle clip, or the rest pose).
    pub base: &'a dyn Fn(f32, &mut [Transform]),
    /// The pose of a named clip at `t` seconds into it; false if there is no such clip.
    pub animation: &'a dyn Fn(&str, f32, &mut [Transform]) -> bool,
    /// Scene objects by name (world metres).
    pub objects: &'a dyn Fn(&str) -> Option<Vec3>,
    /// The character's walking, for `locomotion` (none: scripts that walk are refused).
    pub walker: Option<&'a crate::behavior::locomotion::Walker>,
}
