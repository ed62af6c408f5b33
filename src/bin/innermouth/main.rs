//! The `innermouth` command line: a thin layer over the library.

use std::process::ExitCode;

use clap::Parser;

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
    let cli = args::Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            if is_broken_pipe(&err) {
                return ExitCode::SUCCESS;
            }
            if err
                .chain()
                .any(|e| matches!(e.downcast_ref(), Some(innermouth::Error::Cancelled)))
            {
                eprintln!("innermouth: cancelled; no output was written");
                return ExitCode::from(130);
            }
            eprintln!("innermouth: error: {}", message(&err));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", each cause once: the library's
/// messages already quote their operating-system or codec cause, which is
/// also their `source()`.
fn message(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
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
    match cli.command {
        args::Command::Animate(a) => cmd_animate::run(a),
        args::Command::Apply(a) => cmd_apply::run(a),
        args::Command::Empty(a) => cmd_empty::run(a),
        args::Command::Landmarks(a) => cmd_landmarks::run(a),
        args::Command::Plan(a) => cmd_plan::run(a),
        args::Command::Sheet(a) => cmd_sheet::run(a),
        args::Command::Db(a) => cmd_db::run(a),
        args::Command::Teeth(a) => cmd_teeth::run(a),
        args::Command::Eval(a) => cmd_eval::run(a),
        args::Command::Timing(a) => cmd_timing::run(a),
    }
}
