//! Retarget Studio application: the egui studio and the headless CLI behind the `retarget` binary.

pub mod audio;
pub mod battery;
pub mod behaviors;
pub mod bml;
pub mod bvh_out;
pub mod cli;
pub mod cores;
pub mod espeak;
pub mod framing;
pub mod job;
pub mod library;
pub mod load;
pub mod render;
pub mod render_job;
pub mod report;
pub mod save;
pub mod set_export;
pub mod studio;
pub mod transfer;
