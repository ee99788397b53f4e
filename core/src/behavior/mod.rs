//! What acts on a mapped character (paper §5): behavior sets and their manifests, the
//! synthesiser of the built-in set, the per-frame controllers (gaze, head, reach), the
//! locomotion controller, BML scripts that schedule them, and the demo character they are shown
//! on.
//!
//! ```text
//! set (manifest) ──> synth / motion files ──> clips ──> retarget ──> clips on the character
//!                                                                     │
//! bml (script) ──> schedule ──> controllers (gaze, head, reach) ──────┤──> poses per frame
//!                               locomotion (Walker: clips cut to cycles, blended, foot plants)
//! ```

pub mod bml;
pub mod controllers;
pub mod demo;
pub mod describe;
pub mod locomotion;
pub mod set;
pub mod synth;
