//! The command line: its commands, and its entry: parse, run, report an
//! error once, exit.
//!
//! Apart from `main.rs` so that the Python package's `innermouth` command
//! runs this same entry from its extension module. Each command's
//! arguments are in its `cmd_*` file, the groups several share in
//! `args.rs`.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Photorealistic inner mouth (teeth and a moving tongue) for speech animations.
#[derive(Debug, Parser)]
#[command(name = "innermouth", version, about)]
pub struct Cli {
    /// The `ffmpeg` binary to use (its `ffprobe` is taken from beside it
    /// when there; without one, files are probed with `ffmpeg -i`)
    /// [default: $INNERMOUTH_FFMPEG, else `ffmpeg` and `ffprobe` on the PATH]
    #[arg(long, global = true, value_name = "PATH")]
    pub ffmpeg: Option<PathBuf>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Find the face and its 68 landmarks in every frame of a video, an image
    /// or a folder of frames.
    Landmarks(crate::cmd_landmarks::LandmarksArgs),
    /// The filter: give a speech animation real teeth, a moving tongue and a
    /// re-synthesised mouth.
    Apply(crate::cmd_apply::ApplyArgs),
    /// Empty the inner mouth of a real talking video (dark flat colour), as a
    /// poor animation shows it.
    Empty(crate::cmd_empty::EmptyArgs),
    /// A mouth contact sheet of a video: every n-th frame zoomed on the
    /// mouth, side-by-side panels cut alike.
    Sheet(crate::cmd_sheet::SheetArgs),
    /// Make a (poor) speech animation from one photo and a timing file, with
    /// a dark, empty inner mouth: the kind of input the filter fixes.
    Animate(crate::cmd_animate::AnimateArgs),
    /// Plan the tongue from a timing file: groups, frames, database images.
    Plan(crate::cmd_plan::PlanArgs),
    /// Inspect, view and build image databases (.imdb).
    Db(crate::cmd_db::DbArgs),
    /// The teeth database from one photo, teeth placement, contact sheets.
    Teeth(crate::cmd_teeth::TeethArgs),
    /// The evaluation protocol: empty the inner mouth of real talking
    /// videos, re-generate it with each method, compare with the real frames.
    Eval(crate::cmd_eval::EvalArgs),
    /// Phones and words with their times, found in the speech of a video
    /// or audio file (forced alignment of --transcript, or phone
    /// recognition), as a Praat TextGrid or JSON.
    Timing(crate::cmd_timing::TimingArgs),
}

/// Runs the command line `args` (the program name first) and gives the
/// process's exit code: 0, 1 on an error, 130 when cancelled, 2 on a usage
/// error (clap prints it).
pub fn main(args: impl IntoIterator<Item = OsString>) -> u8 {
    let cli = match Cli::try_parse_from(args) {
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

fn run(cli: Cli) -> anyhow::Result<()> {
    if let Some(p) = &cli.ffmpeg {
        innermouth::video::tools::set_ffmpeg(Some(p.clone()));
    }
    match cli.command {
        Command::Animate(a) => crate::cmd_animate::run(a),
        Command::Apply(a) => crate::cmd_apply::run(a),
        Command::Empty(a) => crate::cmd_empty::run(a),
        Command::Landmarks(a) => crate::cmd_landmarks::run(a),
        Command::Plan(a) => crate::cmd_plan::run(a),
        Command::Sheet(a) => crate::cmd_sheet::run(a),
        Command::Db(a) => crate::cmd_db::run(a),
        Command::Teeth(a) => crate::cmd_teeth::run(a),
        Command::Eval(a) => crate::cmd_eval::run(a),
        Command::Timing(a) => crate::cmd_timing::run(a),
    }
}
