//! The `innermouth` command line: a thin layer over the library.

use std::process::ExitCode;

mod app;
mod args;
mod cancel;
mod cmd_animate;
mod cmd_apply;
mod cmd_db;
mod cmd_empty;
mod cmd_eval;
mod cmd_landmarks;
mod cmd_plan;
mod cmd_sheet;
mod cmd_teeth;
mod cmd_timing;
mod progress;

fn main() -> ExitCode {
    ExitCode::from(app::main(std::env::args_os()))
}
