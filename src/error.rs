//! The library's one error type.
//!
//! Every fallible function returns [`Result`]. Variants carry the file (or
//! other value) that was wrong and what was expected, and keep their cause in
//! `#[source]`, so the binary can print a full chain with `{:#}`. The enum is
//! `#[non_exhaustive]`: stages add variants as they grow.

use std::path::PathBuf;

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in innermouth.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{op} {path}: {source}")]
    Io {
        /// What was being done ("reading", "writing", "renaming", ...).
        op: &'static str,
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An image file could not be decoded or encoded.
    #[error("image {path}: {source}")]
    Image {
        /// The file concerned.
        path: PathBuf,
        /// The codec's error.
        #[source]
        source: image::ImageError,
    },
    /// `ffmpeg`/`ffprobe` is not installed or could not be started.
    #[error(
        "{program} could not be started as {}: install ffmpeg (`apt-get install ffmpeg`, or \
         `pip install imageio-ffmpeg`), or name its binary with --ffmpeg or ${}",
        tried.display(),
        crate::video::tools::FFMPEG_ENV
    )]
    FfmpegMissing {
        /// `ffmpeg` or `ffprobe`.
        program: &'static str,
        /// The program as it was started (a name looked up on the `PATH`,
        /// or a path).
        tried: PathBuf,
        /// Why it could not be started.
        #[source]
        source: std::io::Error,
    },
    /// ffmpeg failed on a file; `message` quotes ffmpeg's own stderr.
    #[error("video {path}: {what}: {message}")]
    Video {
        /// The video concerned.
        path: PathBuf,
        /// What went wrong, in our words.
        what: String,
        /// ffmpeg's own message (last lines of its stderr), possibly empty.
        message: String,
    },
    /// The landmark model file is missing or damaged.
    #[error(
        "landmark model {path}: {what}; install it with `apt-get install libdlib-data` \
             (it provides /usr/share/dlib/shape_predictor_68_face_landmarks.dat), or pass --model \
             / set INNERMOUTH_LANDMARK_MODEL"
    )]
    LandmarkModel {
        /// The model path tried.
        path: PathBuf,
        /// What is wrong with it.
        what: String,
    },
    /// No face was found where one is required (e.g. a teeth photo).
    #[error("{path}: no face found")]
    NoFace {
        /// The image concerned.
        path: PathBuf,
    },
    /// A parameter or input value is out of its valid range.
    #[error("invalid {what}: {value} (expected {expected})")]
    Invalid {
        /// Which parameter.
        what: &'static str,
        /// The value given.
        value: String,
        /// What would have been valid.
        expected: String,
    },
    /// A JSON document could not be written or read.
    #[error("json {path}: {source}")]
    Json {
        /// The file concerned.
        path: PathBuf,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    // --- timing / tongue plan ---
    /// A timing file could not be parsed.
    #[error("{path}:{line}: {what} (expected {expected})")]
    TimingParse {
        /// The timing file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What was found.
        what: String,
        /// What was expected there.
        expected: String,
    },
    /// A timing file parsed but does not make sense as a whole (times that
    /// go backwards across entries, frames outside the video, ...).
    #[error("{path}: {what}")]
    Timing {
        /// The timing file.
        path: PathBuf,
        /// What is wrong, with the values concerned.
        what: String,
    },
    /// The speech model (PocketSphinx's US English model) is missing or
    /// damaged.
    #[error(
        "speech model {path}: {what}; install it with `apt-get install pocketsphinx-en-us`, \
         or set INNERMOUTH_SPEECH_MODEL to a directory holding en-us/ and en-us-phone.lm.bin"
    )]
    SpeechModel {
        /// The model path tried.
        path: PathBuf,
        /// What is wrong with it.
        what: String,
    },
    /// The speech engine failed on an utterance.
    #[error("speech engine: {what}")]
    Speech {
        /// What went wrong.
        what: String,
    },
    /// An audio track could not be read.
    #[error("audio {path}: {what}: {message}")]
    Audio {
        /// The file concerned.
        path: PathBuf,
        /// What went wrong, in our words.
        what: String,
        /// ffmpeg's own message (last lines of its stderr), possibly empty.
        message: String,
    },
    /// A tongue plan could not be made.
    #[error("tongue plan: {what}")]
    Plan {
        /// What is wrong, with the values concerned.
        what: String,
    },
    // --- db ---
    /// A database file is not a database, is of another version, is truncated
    /// or its structure is inconsistent.
    #[error("database {path}: {what}")]
    DbFormat {
        /// The database file.
        path: PathBuf,
        /// What is wrong, with the offending value and what was expected.
        what: String,
    },
    /// A checksum in a database file does not match its content (the file is
    /// damaged); nothing from the damaged part is ever returned.
    #[error("database {path}: checksum mismatch in {part} (stored {stored:08x}, computed {computed:08x}); the file is damaged, rebuild it")]
    DbChecksum {
        /// The database file.
        path: PathBuf,
        /// Which part: "header", "metadata", "image 12", ...
        part: String,
        /// The checksum stored in the file.
        stored: u32,
        /// The checksum of the bytes read.
        computed: u32,
    },
    /// A syllable-group annotation file has a bad line.
    #[error("annotation {path}, line {line}: {what}")]
    Annotation {
        /// The annotation file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        what: String,
    },
    /// A syllable-group annotation is well-formed but does not cover the
    /// groups correctly (missing, repeated or overlapping groups).
    #[error("annotation {path}: {what}")]
    AnnotationGroups {
        /// The annotation file.
        path: PathBuf,
        /// Which groups are missing or overlap.
        what: String,
    },
    // --- teeth ---
    /// A teeth photo cannot give a teeth database (closed lips, no visible
    /// teeth, several faces of similar size).
    #[error("teeth photo {path}: {what}")]
    TeethPhoto {
        /// The photo concerned.
        path: PathBuf,
        /// What is wrong, with the measured values.
        what: String,
    },
    /// A teeth database file is damaged or of another format.
    #[error("teeth database {path}: {what}")]
    TeethDb {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, with the expected value.
        what: String,
    },
    // --- pipeline ---
    /// The job was stopped by its caller (e.g. Ctrl-C); nothing was left
    /// under the output's name.
    #[error("cancelled; no output was written")]
    Cancelled,
}

/// The value called `name` in a table of named choices (`Preset::ALL`
/// and the like), else [`Error::Invalid`] for `what` with `expected`.
pub(crate) fn by_name<T: Copy>(
    table: &[(&str, T)],
    name: &str,
    what: &'static str,
    expected: &str,
) -> Result<T> {
    table
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .ok_or_else(|| Error::Invalid {
            what,
            value: name.to_string(),
            expected: expected.into(),
        })
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(op: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            op,
            path: path.into(),
            source,
        }
    }
}
