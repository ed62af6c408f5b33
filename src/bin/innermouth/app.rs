//! The command line's entry: parse, run, report an error once, exit.
//!
//! Apart from `main.rs` so that the Python package's `innermouth` command
//! runs this same entry from its extension module.

use std::ffi::OsString;

use clap::Parser;

use crate::args;

/// Runs the command line `args` (the program name first) and gives the
/// process's exit code: 0, 1 on an error, 130 when cancelled, 2 on a usage
/// error (clap prints it).
pub fn main(args: impl IntoIterator<Item = OsString>) -> u8 {
    let cli = match args::Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            return u8::try_from(code).unwrap_or(2);
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(err) => {
            if is_broken_pipe(&err) {
                return 0;
            }
            if err
                .chain()
                .any(|e| matches!(e.downcast_ref(), Some(innermouth::Error::Cancelled)))
            {
                eprintln!("innermouth: cancelled; no output was written");
                return 130;
            }
            eprintln!("innermouth: error: {}", message(err.as_ref()));
            1
        }
    }
}

/// The error and its causes joined by ": ", each cause once: the library's
/// messages already quote their operating-system or codec cause, which is
/// also their `source()`. (The Python package's exceptions carry the same
/// message.)
pub fn message(err: &(dyn std::error::Error + 'static)) -> String {
    let mut out = String::new();
    let mut cause = Some(err);
    while let Some(c) = cause {
        cause = c.source();
        let text = c.to_string();
        if out.is_empty() {
            out = text;
        } else if !out.ends_with(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: args::Cli) -> anyhow::Result<()> {
    if let Some(p) = &cli.ffmpeg {
        innermouth::video::tools::set_ffmpeg(Some(p.clone()));
    }
    match cli.command {
        args::Command::Animate(a) => crate::cmd_animate::run(a),
        args::Command::Apply(a) => crate::cmd_apply::run(a),
        args::Command::Empty(a) => crate::cmd_empty::run(a),
        args::Command::Landmarks(a) => crate::cmd_landmarks::run(a),
        args::Command::Plan(a) => crate::cmd_plan::run(a),
        args::Command::Sheet(a) => crate::cmd_sheet::run(a),
        args::Command::Db(a) => crate::cmd_db::run(a),
        args::Command::Teeth(a) => crate::cmd_teeth::run(a),
        args::Command::Eval(a) => crate::cmd_eval::run(a),
        args::Command::Timing(a) => crate::cmd_timing::run(a),
    }
}
