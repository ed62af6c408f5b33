//! `innermouth timing`: phones and words with their times, found in the
//! speech of a video or audio file.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use innermouth::pipeline::Progress;
use innermouth::timing::speech::{self, Engine, Transcript};

use crate::progress::FrameBar;

/// `innermouth timing`.
#[derive(Debug, Args)]
pub struct TimingArgs {
    /// A video or audio file (anything ffmpeg reads).
    pub input: PathBuf,
    /// The words spoken: the text itself, or a file holding it. With it the
    /// words are aligned (and the `words` tier filled); without it the
    /// phones are recognised.
    #[arg(long, value_name = "TEXT|FILE")]
    pub transcript: Option<String>,
    /// The timing file to write: `.json`, else a Praat TextGrid (tiers
    /// `words` and `phones`).
    #[arg(long, value_name = "OUT.TextGrid|OUT.json")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: TimingArgs) -> anyhow::Result<()> {
    let mut inputs = vec![a.input.clone()];
    if let Some(t) = &a.transcript {
        inputs.push(PathBuf::from(t));
    }
    innermouth::output::ensure_not_input(&a.out, &inputs)?;
    let transcript = a
        .transcript
        .as_deref()
        .map(Transcript::from_arg)
        .transpose()?;
    let audio = innermouth::video::audio::read(&a.input)?;
    if !audio.has_audio {
        bail!(
            "{} has no audio track: there is no speech to time",
            a.input.display()
        );
    }
    let mut engine = Engine::new()?;
    let bar = FrameBar::new("timing", a.quiet || audio.seconds() < 10.0);
    let started = std::time::Instant::now();
    let mut progress = |done: usize, total: usize| {
        bar.update(Progress {
            done: done as u64,
            total: Some(total as u64),
        })
    };
    let timing = match &transcript {
        Some(t) => engine.align(&audio.samples, t, &mut progress),
        None => engine.recognise(&audio.samples, &mut progress),
    }
    .with_context(|| format!("finding the timing of {}", a.input.display()))?;
    bar.finish();
    for w in &timing.warnings {
        eprintln!("warning: {w}");
    }
    speech::write::write(&timing, &a.out)?;
    if !a.quiet {
        let secs = started.elapsed().as_secs_f64();
        eprintln!(
            "wrote {} ({:.1} s of audio, {} phones, {} words) in {secs:.1} s ({:.0}x real time)",
            a.out.display(),
            audio.seconds(),
            timing.phones.iter().filter(|p| p.phone.is_some()).count(),
            timing.words.len(),
            audio.seconds() / secs.max(1e-9)
        );
    }
    Ok(())
}
