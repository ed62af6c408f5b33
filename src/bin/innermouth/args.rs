//! Command-line arguments (clap). Validated into library configs in `main.rs`;
//! the library never sees clap.

use clap::{Parser, Subcommand};

/// Photorealistic inner mouth (teeth and a moving tongue) for speech animations.
#[derive(Debug, Parser)]
#[command(name = "innermouth", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the version.
    Version,
    /// Inspect, view and build image databases (.imdb).
    Db(crate::cmd_db::DbArgs),
}
