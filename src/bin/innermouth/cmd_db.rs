//! `innermouth db ...`: inspect, view and build image databases.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use innermouth::db::sheet::{contact_sheet, SheetOptions};
use innermouth::db::Database;

/// `innermouth db` arguments.
#[derive(Debug, Args)]
pub struct DbArgs {
    /// What to do with a database.
    #[command(subcommand)]
    pub command: DbCommand,
}

/// The `db` subcommands.
#[derive(Debug, Subcommand)]
pub enum DbCommand {
    /// Print counts, persons, groups and sizes of a database.
    Info {
        /// The database file (.imdb).
        file: PathBuf,
        /// Also verify every image's checksum (reads the whole file).
        #[arg(long)]
        verify: bool,
    },
    /// Write a contact sheet (a grid of the database's images) as PNG.
    Sheet {
        /// The database file (.imdb).
        file: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Only entries of this syllable group, e.g. "D,A(te),B(ta)".
        #[arg(long)]
        group: Option<String>,
        /// Only entries of this person.
        #[arg(long)]
        person: Option<String>,
        /// At most this many images, spread evenly.
        #[arg(long, default_value_t = 48)]
        max: usize,
        /// Images per row.
        #[arg(long, default_value_t = 8)]
        columns: u32,
        /// Scale of each image.
        #[arg(long, default_value_t = 0.5)]
        scale: f32,
        /// Colour under transparent pixels as R,G,B (default: a checkerboard).
        #[arg(long, value_parser = parse_rgb)]
        background: Option<[u8; 3]>,
    },
    /// Tongue databases.
    Tongue(TongueArgs),
    /// Lip databases.
    Lip(LipArgs),
}

/// `innermouth db lip` arguments.
#[derive(Debug, Args)]
pub struct LipArgs {
    /// Which lip database to make.
    #[command(subcommand)]
    pub command: LipCommand,
}

/// The `db lip` subcommands.
#[derive(Debug, Subcommand)]
pub enum LipCommand {
    /// Build a lip database from ordinary speech videos: landmarks, roll
    /// removed, scale normalised by the inter-eye distance, crops centred on
    /// the mouth; blurred, faceless and near-duplicate frames skipped.
    Build {
        /// The speech videos.
        #[arg(required = true)]
        videos: Vec<PathBuf>,
        /// The person of each video, in order (give it once per video, or
        /// not at all to use the file names).
        #[arg(long)]
        person: Vec<String>,
        /// The database to write (.imdb).
        #[arg(long)]
        out: PathBuf,
        /// Inter-eye distance of the working scale, px.
        #[arg(long, default_value_t = innermouth::db::lips::WORKING_EYE_DISTANCE)]
        eye_distance: f32,
        /// Crop size as WxH.
        #[arg(long, default_value = "241x201")]
        crop: String,
        /// Relative blur threshold (fraction of the video's median sharpness).
        #[arg(long, default_value_t = 0.5)]
        blur_ratio: f32,
        /// Near-duplicate threshold (mean absolute grey difference).
        #[arg(long, default_value_t = 0.75)]
        duplicate_threshold: f32,
        /// The dlib 68-point model [default: $INNERMOUTH_LANDMARK_MODEL, else
        /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
        #[arg(long)]
        model: Option<PathBuf>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

fn lip(args: LipArgs) -> anyhow::Result<()> {
    use innermouth::db::lips::{build_lip_db, LipBuildOptions, LipSource};
    let LipCommand::Build {
        videos,
        person,
        out,
        eye_distance,
        crop,
        blur_ratio,
        duplicate_threshold,
        model,
        quiet,
    } = args.command;
    let (cw, ch) = crop
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .with_context(|| format!("--crop {crop:?}: expected WxH such as 241x201"))?;
    let sources = LipSource::for_videos(&videos, &person)?;
    let opts = LipBuildOptions {
        eye_distance,
        crop_width: cw,
        crop_height: ch,
        blur_ratio,
        duplicate_threshold,
        ..LipBuildOptions::default()
    };
    let detector = innermouth::face::DlibLandmarks::new(model.as_deref())?;
    let bar = progress_bar(0, "");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let start = std::time::Instant::now();
    let mut current = usize::MAX;
    let report = build_lip_db(&sources, &out, &opts, detector, |vi, done, expected| {
        if vi != current {
            current = vi;
            bar.set_message(format!(
                "{}/{} {}",
                vi + 1,
                sources.len(),
                sources[vi].video.display()
            ));
            bar.set_length(expected.unwrap_or(0));
        }
        if expected.is_some_and(|e| done > e) {
            bar.set_length(done);
        }
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f32();
    println!("video\tperson\tframes\tkept\tno-face\tblurred\tduplicates");
    for r in &report.videos {
        println!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}",
            r.video.display(),
            r.person,
            r.frames,
            r.kept,
            r.no_face,
            r.blurred,
            r.duplicates
        );
    }
    let mut persons: Vec<&str> = report.videos.iter().map(|r| r.person.as_str()).collect();
    persons.sort_unstable();
    persons.dedup();
    println!(
        "{}: {} entries, {} persons, {} bytes, built in {secs:.1} s",
        out.display(),
        report.summary.entries,
        persons.len(),
        report.summary.file_len
    );
    Ok(())
}

/// `innermouth db tongue` arguments.
#[derive(Debug, Args)]
pub struct TongueArgs {
    /// Which tongue database to make.
    #[command(subcommand)]
    pub command: TongueCommand,
}

/// The `db tongue` subcommands.
#[derive(Debug, Subcommand)]
pub enum TongueCommand {
    /// Build a tongue database from a capture video and its syllable-group
    /// annotation (lines "GROUP FIRST LAST", 0-based inclusive frames, e.g.
    /// "D,A(te),B(ta) 120 181"; all 149 groups, no overlaps).
    Build {
        /// The capture video (tongue visible, mouth held open).
        video: PathBuf,
        /// The annotation file giving each syllable group's frame range.
        #[arg(long)]
        groups: PathBuf,
        /// The database to write (.imdb).
        #[arg(long)]
        out: PathBuf,
        /// Name of the person filmed (default: the video's file name).
        #[arg(long)]
        person: Option<String>,
        /// Region of the frame to crop as X,Y,W,H (default: the largest
        /// centred 241:201 region); it is resized to 241x201.
        #[arg(long, value_parser = parse_rect)]
        crop: Option<innermouth::db::capture::CropRect>,
    },
    /// Render the built-in procedural tongue database (all 149 syllable groups).
    Builtin {
        /// The database to write (.imdb).
        #[arg(long)]
        out: PathBuf,
        /// Render only these groups (repeatable), e.g. --only "D,A(te),B(ta)".
        #[arg(long)]
        only: Vec<String>,
        /// Brightness multiplier of the tongue.
        #[arg(long, default_value_t = 1.0)]
        brightness: f32,
        /// Strength of the moist specular highlight, 0..1.
        #[arg(long, default_value_t = 0.45)]
        specular: f32,
        /// Strength of the papillae texture, 0..1.
        #[arg(long, default_value_t = 1.0)]
        papillae: f32,
        /// Dorsum colour as R,G,B (sRGB 0..255).
        #[arg(long, value_parser = parse_rgb)]
        colour: Option<[u8; 3]>,
        /// Seed of the texture noise.
        #[arg(long, default_value_t = 1)]
        seed: u32,
    },
}

fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("{s:?}: expected R,G,B such as 196,118,124"));
    }
    let mut out = [0u8; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse()
            .map_err(|_| format!("{s:?}: {p:?} is not a number 0..255"))?;
    }
    Ok(out)
}

fn parse_rect(s: &str) -> Result<innermouth::db::capture::CropRect, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected X,Y,W,H in px, such as 100,180,320,267"))?;
    match v[..] {
        [x, y, width, height] => Ok(innermouth::db::capture::CropRect {
            x,
            y,
            width,
            height,
        }),
        _ => Err(format!("{s:?}: expected four numbers X,Y,W,H")),
    }
}

fn tongue(args: TongueArgs) -> anyhow::Result<()> {
    use innermouth::db::capture;
    use innermouth::tongue::procedural::{self, Group, TongueStyle};
    use innermouth::tongue::segment::{segment, tongue_layer, SegmentParams};
    match args.command {
        TongueCommand::Build {
            video,
            groups,
            out,
            person,
            crop,
        } => {
            innermouth::output::ensure_not_input(&out, &[&video, &groups])?;
            let spans = capture::read_annotation(&groups, &procedural::all_group_names())?;
            let total: u64 = spans.iter().map(|s| u64::from(s.last - s.first) + 1).sum();
            let bar = progress_bar(total, "segmenting frames");
            let params = SegmentParams::default();
            let start = std::time::Instant::now();
            let summary = capture::build_tongue_db(
                &video,
                &spans,
                &out,
                &capture::CaptureOptions { person, crop },
                |mouth| tongue_layer(mouth, &segment(mouth, &params)),
                |done, _| bar.set_position(done),
            )?;
            bar.finish_and_clear();
            println!(
                "{}: {} images, {} groups, {} bytes, {:.1} s",
                out.display(),
                summary.entries,
                spans.len(),
                summary.file_len,
                start.elapsed().as_secs_f32()
            );
            Ok(())
        }
        TongueCommand::Builtin {
            out,
            only,
            brightness,
            specular,
            papillae,
            colour,
            seed,
        } => {
            let groups: Vec<Group> = if only.is_empty() {
                procedural::all_groups()
            } else {
                only.iter()
                    .map(|n| {
                        Group::parse(n).with_context(|| {
                            format!(
                                "--only {n:?} is not one of the 149 syllable groups \
                                 (spelled like \"D,A(te),B(ta)\" or \"C(pe),A(e),D\")"
                            )
                        })
                    })
                    .collect::<anyhow::Result<_>>()?
            };
            let mut style = TongueStyle {
                brightness,
                specular,
                papillae,
                seed,
                ..TongueStyle::default()
            };
            if let Some(c) = colour {
                style.dorsum = c;
            }
            let bar = progress_bar(groups.len() as u64, "rendering groups");
            let start = std::time::Instant::now();
            let summary = procedural::write_database(&out, &groups, &style, |done, _| {
                bar.set_position(done as u64)
            })?;
            bar.finish_and_clear();
            println!(
                "{}: {} images, {} groups, {} bytes, {:.1} s",
                out.display(),
                summary.entries,
                groups.len(),
                summary.file_len,
                start.elapsed().as_secs_f32()
            );
            Ok(())
        }
    }
}

fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {elapsed}/{eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_owned());
    bar
}

/// Runs `innermouth db ...`.
pub fn run(args: DbArgs) -> anyhow::Result<()> {
    match args.command {
        DbCommand::Info { file, verify } => info(&file, verify),
        DbCommand::Tongue(t) => tongue(t),
        DbCommand::Lip(l) => lip(l),
        DbCommand::Sheet {
            file,
            out,
            group,
            person,
            max,
            columns,
            scale,
            background,
        } => {
            innermouth::output::ensure_not_input(&out, &[&file])?;
            let db = Database::open(&file)?;
            let opts = SheetOptions {
                group,
                person,
                max,
                columns,
                scale,
                background,
            };
            let sheet = contact_sheet(&db, &opts)?;
            innermouth::raster::write_png(&out, &sheet)?;
            println!(
                "{}: {} of {} images",
                out.display(),
                innermouth::db::sheet::select(&db, &opts).len(),
                db.len()
            );
            Ok(())
        }
    }
}

fn info(file: &std::path::Path, verify: bool) -> anyhow::Result<()> {
    let db = Database::open(file)?;
    if verify {
        db.verify()
            .with_context(|| format!("verifying {}", file.display()))?;
    }
    let s = db.stats();
    println!("file: {}", file.display());
    if !db.description().is_empty() {
        println!("description: {}", db.description());
    }
    println!("entries: {}", s.entries);
    println!(
        "file size: {} bytes ({:.1} MiB), raw pixels {} bytes",
        s.file_len,
        s.file_len as f64 / (1024.0 * 1024.0),
        s.pixel_bytes
    );
    let sizes: Vec<String> = s.sizes.iter().map(|(w, h)| format!("{w}x{h}")).collect();
    println!("image sizes: {}", sizes.join(", "));
    for (kind, n) in &s.kinds {
        println!("kind {}: {n}", kind.name());
    }
    println!("persons: {}", s.persons.len());
    for (p, n) in &s.persons {
        println!("  {p}: {n}");
    }
    println!("syllable groups: {}", s.groups.len());
    if verify {
        println!("checksums: all {} images verified", s.entries);
    }
    Ok(())
}
