//! `retarget`: opens the studio, or runs a headless subcommand.

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let mut out = std::io::stdout();
    let mut err = std::io::stderr();
    let cli = match retarget_app::cli::parse(args, &mut out, &mut err, retarget_app::cli::Terminals::detect()) {
        Ok(c) => c,
        Err(code) => return ExitCode::from(code as u8),
    };
    let code = match &cli.command {
        Some(cmd) => retarget_app::cli::run(cmd, &mut out, &mut err),
        None => retarget_app::studio::run(&cli.files, cli.smoke.as_deref()),
    };
    ExitCode::from(u8::try_from(code).unwrap_or(1))
}
