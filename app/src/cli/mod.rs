//! Headless command-line interface: one file per subcommand, each a thin shell that parses its
//! arguments, calls one library function and prints the result. This file holds the `Cli` and
//! `Command` definitions, `parse`, `run` (the dispatch) and the shared output and exit-code
//! handling. Exit codes: 0 success, 2 unreadable or malformed input, 1 anything else (bad
//! arguments, failed writes).

mod behaviors;
mod bml;
mod inspect;
mod map;
mod render;
mod speak;
mod test_behaviors;
mod transfer;
mod vrm;

use std::{ffi::OsString, io::Write, path::Path, path::PathBuf};

use clap::{Args, Parser, Subcommand};

pub use self::{
    behaviors::{BehaviorsArgs, OutFormat, parse_shard},
    bml::BmlArgs,
    inspect::InspectArgs,
    map::MapArgs,
    render::RenderArgs,
    speak::SpeakArgs,
    test_behaviors::TestBehaviorsArgs,
    transfer::{RootScaleArg, TransferArgs},
    vrm::{VrmArgs, parse_meta},
};
use crate::{
    behaviors::ExportFormat,
    job::JobError,
    load::{self, LoadError, LoadOptions},
};

/// Exit code: success.
pub const EXIT_OK: i32 = 0;
/// Exit code: anything else (bad arguments, failed output).
pub const EXIT_OTHER: i32 = 1;
/// Exit code: input cannot be read or is malformed.
pub const EXIT_INPUT: i32 = 2;
/// Exit code of `map`: the skeleton is not a humanoid (the report is still printed).
pub const EXIT_NOT_HUMANOID: i32 = 3;

/// Retarget Studio: automatic joint mapping and motion retargeting for humanoid characters.
#[derive(Parser, Debug)]
#[command(name = "retarget", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// Subcommand; without one the studio opens.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Files to open in the studio (BVH, glTF, GLB, VRM, VRMA).
    pub files: Vec<PathBuf>,
    /// Studio: render a few frames, save a screenshot to this PNG and quit (for CI and docs).
    #[arg(long, value_name = "PNG")]
    pub smoke: Option<PathBuf>,
}

/// Headless subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print a file's joint tree, units, axes, rest pose, skins, meshes, clips and warnings.
    Inspect(InspectArgs),
    /// Guess the joint map to the canonical humanoid, with confidence and runner-up per bone.
    Map(MapArgs),
    /// Retarget a clip onto another character and write BVH, GLB or VRM Animation (.vrma).
    Transfer(TransferArgs),
    /// Render a file, or a retarget side by side with foot paths, to a PNG (no window needed).
    Render(RenderArgs),
    /// Retarget a whole behavior set (default: the built-in one) onto a character.
    Behaviors(BehaviorsArgs),
    /// Run the behavior battery (gaze, nod, shake, reaches) on a character and print each measure.
    TestBehaviors(TestBehaviorsArgs),
    /// Perform a BML script on a character and write it as BVH, GLB or VRMA.
    Bml(BmlArgs),
    /// Write a character as a VRM 1.0 avatar (humanoid table from its map, T-pose facing +Z).
    Vrm(VrmArgs),
    /// Make a character say a text (espeak-ng): its own mouth shapes and blinks as a GLB, the
    /// voice as a WAV beside it.
    Speak(SpeakArgs),
}

/// Unit and axis overrides shared by subcommands.
#[derive(Args, Debug, Clone, Default)]
pub struct FrameArgs {
    /// Up axis of the file: x, y, z, -x, -y, -z (default: detected).
    #[arg(long, value_parser = load::parse_axis, allow_hyphen_values = true)]
    pub up: Option<retarget_core::Axis>,
    /// Length unit of the file: m, dm, cm, mm, in, ft, asf, or metres per unit (default: detected).
    #[arg(long, value_parser = load::parse_unit)]
    pub unit: Option<(String, f32)>,
}

impl FrameArgs {
    /// The overrides as load options.
    fn options(&self) -> LoadOptions {
        LoadOptions { up: self.up, unit: self.unit.clone(), ..LoadOptions::default() }
    }
}

/// Which of the two output streams are terminals: help and usage errors are coloured only there.
#[derive(Debug, Clone, Copy, Default)]
pub struct Terminals {
    /// Standard output is a terminal.
    pub out: bool,
    /// Standard error is a terminal.
    pub err: bool,
}

impl Terminals {
    /// The process's own standard output and error.
    #[must_use]
    pub fn detect() -> Self {
        use std::io::IsTerminal;
        Self { out: std::io::stdout().is_terminal(), err: std::io::stderr().is_terminal() }
    }
}

/// Parses arguments; on `--help`/`--version` or a usage error, prints and returns the exit code.
/// The text carries colour escapes only for a stream `terminals` says is a terminal.
pub fn parse(args: Vec<OsString>, out: &mut dyn Write, err: &mut dyn Write, terminals: Terminals) -> Result<Cli, i32> {
    Cli::try_parse_from(args).map_err(|e| {
        let code = if e.use_stderr() { EXIT_OTHER } else { EXIT_OK };
        let styled = e.render();
        let colour = if e.use_stderr() { terminals.err } else { terminals.out };
        let text = if colour { styled.ansi().to_string() } else { styled.to_string() };
        let _ = if e.use_stderr() { write!(err, "{text}") } else { write!(out, "{text}") };
        code
    })
}

/// Runs a headless subcommand and returns the process exit code.
pub fn run(command: &Command, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    match command {
        Command::Inspect(a) => inspect::run(a, out, err),
        Command::Map(a) => map::run(a, out, err),
        Command::Transfer(a) => transfer::run(a, out, err),
        Command::Render(a) => render::run(a, out, err),
        Command::Behaviors(a) => behaviors::run(a, out, err),
        Command::TestBehaviors(a) => test_behaviors::run(a, out, err),
        Command::Bml(a) => bml::run(a, out, err),
        Command::Vrm(a) => vrm::run(a, out, err),
        Command::Speak(a) => speak::run(a, out, err),
    }
}

/// Writes `error: msg` and returns `code`.
fn fail(err: &mut dyn Write, code: i32, msg: String) -> i32 {
    let _ = writeln!(err, "error: {msg}");
    code
}

/// Writes a failed job's error and returns its exit code: [`EXIT_INPUT`] for bad input,
/// [`EXIT_OTHER`] for anything else.
fn fail_job(err: &mut dyn Write, e: JobError) -> i32 {
    match e {
        JobError::Input(msg) => fail(err, EXIT_INPUT, msg),
        JobError::Other(msg) => fail(err, EXIT_OTHER, msg),
    }
}

/// Writes a load error and returns [`EXIT_INPUT`].
fn report_load_error(e: &LoadError, err: &mut dyn Write) -> i32 {
    let _ = writeln!(err, "error: {e}");
    EXIT_INPUT
}

/// Writes a JSON object, pretty-printed, and a newline.
fn write_json(out: &mut dyn Write, v: &serde_json::Value) -> std::io::Result<()> {
    serde_json::to_writer_pretty(&mut *out, v).map_err(std::io::Error::other).and_then(|()| writeln!(out))
}

/// The output format a file name asks for: `.bvh` or `.glb` (any case); `None` for anything
/// else.
fn output_format(path: &Path) -> Option<ExportFormat> {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("bvh") => Some(ExportFormat::Bvh),
        Some("glb") => Some(ExportFormat::Glb),
        Some("vrma") => Some(ExportFormat::Vrma),
        _ => None,
    }
}
