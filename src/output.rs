//! Atomic outputs: nothing half-written ever sits under a final name.
//!
//! Every file the crate writes (videos, databases, JSON, PNG) goes through
//! [`AtomicOutput`]: it is written under a hidden temporary name in the same
//! directory (so the final `rename` is atomic on one file system) and renamed
//! only by [`AtomicOutput::commit`]. Dropping an uncommitted output, which is
//! what happens on an error or a panic, removes the temporary file. Ctrl-C is
//! handled by the binary, which cleans up through the same path.
//!
//! [`ensure_not_input`] refuses an output path that names one of the inputs,
//! so an input is never overwritten.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name, renamed on [`commit`](Self::commit).
#[derive(Debug)]
pub struct AtomicOutput {
    final_path: PathBuf,
    temp_path: PathBuf,
    committed: bool,
}

impl AtomicOutput {
    /// Reserves a temporary name beside `final_path`. The temporary file is
    /// not created: use [`create_file`](Self::create_file) or hand
    /// [`temp_path`](Self::temp_path) to a program such as ffmpeg.
    ///
    /// The temporary name keeps the final extension (ffmpeg picks the
    /// container from it): `dir/.name.innermouth-PID-N.ext`.
    pub fn new(final_path: impl AsRef<Path>) -> Result<Self> {
        let final_path = final_path.as_ref().to_path_buf();
        let file_name = final_path
            .file_name()
            .ok_or_else(|| Error::Invalid {
                what: "output path",
                value: final_path.display().to_string(),
                expected: "a path naming a file".into(),
            })?
            .to_string_lossy()
            .into_owned();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        let temp_name = match final_path.extension() {
            Some(ext) => {
                let stem = final_path.file_stem().unwrap_or_default().to_string_lossy();
                format!(".{stem}.innermouth-{pid}-{n}.{}", ext.to_string_lossy())
            }
            None => format!(".{file_name}.innermouth-{pid}-{n}"),
        };
        let temp_path = final_path.with_file_name(temp_name);
        Ok(AtomicOutput {
            final_path,
            temp_path,
            committed: false,
        })
    }

    /// The temporary path being written.
    pub fn temp_path(&self) -> &Path {
        &self.temp_path
    }

    /// The path the output will have once committed.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Creates (truncates) the temporary file for writing.
    pub fn create_file(&self) -> Result<File> {
        File::create(&self.temp_path).map_err(|e| Error::io("creating", &self.temp_path, e))
    }

    /// Renames the temporary file to the final name.
    pub fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.temp_path, &self.final_path)
            .map_err(|e| Error::io("renaming into place", &self.final_path, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicOutput {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp_path);
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary name, fsync, rename).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let out = AtomicOutput::new(path)?;
    let mut w = BufWriter::new(out.create_file()?);
    w.write_all(bytes)
        .and_then(|_| w.flush())
        .map_err(|e| Error::io("writing", out.temp_path(), e))?;
    let f = w
        .into_inner()
        .map_err(|e| Error::io("writing", out.temp_path(), e.into_error()))?;
    f.sync_all()
        .map_err(|e| Error::io("syncing", out.temp_path(), e))?;
    drop(f);
    out.commit()
}

/// Fails if `output` is the same file as any of `inputs` (compared after
/// resolving symlinks and `..`), so that no input is ever overwritten.
pub fn ensure_not_input<P: AsRef<Path>>(output: &Path, inputs: &[P]) -> Result<()> {
    let Ok(out) = std::fs::canonicalize(output) else {
        return Ok(()); // the output does not exist yet: it cannot be an input
    };
    for input in inputs {
        if let Ok(inp) = std::fs::canonicalize(input.as_ref()) {
            if inp == out {
                return Err(Error::Invalid {
                    what: "output path",
                    value: output.display().to_string(),
                    expected: "a path that is not one of the inputs".into(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_output_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.json");
        {
            let out = AtomicOutput::new(&target).unwrap();
            std::fs::write(out.temp_path(), b"partial").unwrap();
            assert!(out.temp_path().exists());
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn committed_output_has_final_name_and_temp_keeps_extension() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("clip.mp4");
        let out = AtomicOutput::new(&target).unwrap();
        assert_eq!(out.temp_path().extension().unwrap(), "mp4");
        write_atomic(&target, b"x").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"x");
        drop(out);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn refuses_to_overwrite_an_input() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.mp4");
        std::fs::write(&input, b"video").unwrap();
        let same = dir.path().join(".").join("in.mp4");
        assert!(ensure_not_input(&same, &[&input]).is_err());
        assert!(ensure_not_input(&dir.path().join("out.mp4"), &[&input]).is_ok());
    }
}
