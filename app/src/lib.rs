//! Retarget Studio application: the egui studio and the headless CLI behind the `retarget` binary.

pub mod behaviors;
pub mod cli;
pub mod load;
pub mod render;
pub mod save;
pub mod studio;
