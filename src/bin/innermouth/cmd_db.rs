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
    },
}

/// Runs `innermouth db ...`.
pub fn run(args: DbArgs) -> anyhow::Result<()> {
    match args.command {
        DbCommand::Info { file, verify } => info(&file, verify),
        DbCommand::Sheet {
            file,
            out,
            group,
            person,
            max,
            columns,
            scale,
        } => {
            innermouth::output::ensure_not_input(&out, &[&file])?;
            let db = Database::open(&file)?;
            let opts = SheetOptions {
                group,
                person,
                max,
                columns,
                scale,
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
