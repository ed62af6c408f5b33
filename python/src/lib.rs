//! `innermouth._innermouth`: the Python extension module, a thin layer over
//! the library. The Python package (`python/innermouth/`) wraps it in typed
//! functions; this file only converts arguments, releases the interpreter
//! while the library works, and turns the library's errors into Python
//! exceptions with the command line's messages.
//!
//! The command line is compiled in too, from the binary's own modules, so
//! that the package's `innermouth` command is the same program as the
//! binary.

use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use innermouth::face::DlibLandmarks;
use innermouth::pipeline::apply::{self, ApplyJob};
use innermouth::pipeline::frame_filter::{Anchoring, FilterInputs, FrameFilter};
use innermouth::pipeline::settings::Preset;
use innermouth::raster::RgbImage;
use innermouth::timing::{self, Format};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyList};

#[path = "../../src/bin/innermouth/app.rs"]
mod app;
#[path = "../../src/bin/innermouth/args.rs"]
mod args;
#[path = "../../src/bin/innermouth/cancel.rs"]
mod cancel;
#[path = "../../src/bin/innermouth/cmd_animate.rs"]
mod cmd_animate;
#[path = "../../src/bin/innermouth/cmd_apply.rs"]
mod cmd_apply;
#[path = "../../src/bin/innermouth/cmd_db.rs"]
mod cmd_db;
#[path = "../../src/bin/innermouth/cmd_empty.rs"]
mod cmd_empty;
#[path = "../../src/bin/innermouth/cmd_eval.rs"]
mod cmd_eval;
#[path = "../../src/bin/innermouth/cmd_landmarks.rs"]
mod cmd_landmarks;
#[path = "../../src/bin/innermouth/cmd_plan.rs"]
mod cmd_plan;
#[path = "../../src/bin/innermouth/cmd_sheet.rs"]
mod cmd_sheet;
#[path = "../../src/bin/innermouth/cmd_teeth.rs"]
mod cmd_teeth;
#[path = "../../src/bin/innermouth/cmd_timing.rs"]
mod cmd_timing;
#[path = "../../src/bin/innermouth/progress.rs"]
mod progress;

create_exception!(
    _innermouth,
    Error,
    PyException,
    "An innermouth operation failed; the message names the file and what was wrong."
);
create_exception!(
    _innermouth,
    InputError,
    Error,
    "An input file is missing, unreadable or malformed (video, photo, timing, database)."
);
create_exception!(
    _innermouth,
    NoFaceError,
    Error,
    "No face was found where one is needed."
);
create_exception!(_innermouth, MissingToolError, Error, "A program or model innermouth needs (ffmpeg, the landmark model, the speech model) was not found.");

/// The Python exception for a library error, with the command line's
/// message: the error and its causes, each once.
fn py_err(e: innermouth::Error) -> PyErr {
    use innermouth::Error as E;
    let msg = app::message(&e);
    match e {
        E::Cancelled => PyKeyboardInterrupt::new_err(msg),
        E::NoFace { .. } => NoFaceError::new_err(msg),
        E::FfmpegMissing { .. } | E::LandmarkModel { .. } | E::SpeechModel { .. } => {
            MissingToolError::new_err(msg)
        }
        E::Io { .. }
        | E::Image { .. }
        | E::Video { .. }
        | E::Json { .. }
        | E::TimingParse { .. }
        | E::Timing { .. }
        | E::Audio { .. }
        | E::DbFormat { .. }
        | E::DbChecksum { .. }
        | E::Annotation { .. }
        | E::AnnotationGroups { .. }
        | E::TeethPhoto { .. }
        | E::TeethDb { .. } => InputError::new_err(msg),
        _ => Error::new_err(msg),
    }
}

/// A value the library refuses, as [`Error`].
fn invalid(what: impl std::fmt::Display) -> PyErr {
    Error::new_err(what.to_string())
}

/// Runs `work` with the interpreter released, calling `tick` with the
/// interpreter held whenever `work` reports progress; a Ctrl-C seen there
/// (or an exception from `tick`) sets the cancel flag, and is raised once
/// `work` has stopped.
fn detached<T: Send>(
    py: Python<'_>,
    tick: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&AtomicBool, &mut dyn FnMut(u64, Option<u64>)) -> innermouth::Result<T> + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let pending: Mutex<Option<PyErr>> = Mutex::new(None);
    let tick: Option<Py<PyAny>> = tick.map(|t| t.clone().unbind());
    let result = py.detach(|| {
        let mut report = |done: u64, total: Option<u64>| {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            Python::attach(|py| {
                let outcome = py.check_signals().and_then(|()| match &tick {
                    Some(t) => t.call1(py, (done, total)).map(|_| ()),
                    None => Ok(()),
                });
                if let Err(e) = outcome {
                    *pending.lock().expect("not poisoned") = Some(e);
                    cancel.store(true, Ordering::Relaxed);
                }
            });
        };
        work(&cancel, &mut report)
    });
    if let Some(e) = pending.lock().expect("not poisoned").take() {
        return Err(e);
    }
    result.map_err(py_err)
}

/// Runs the filter over a video (`innermouth apply`). Returns a dict of
/// what the run did.
#[pyfunction(name = "apply")]
#[pyo3(signature = (video, teeth, out, timing=None, lips=None, tongue=None, preset="default", side_by_side=false, progress=None, transcript=None, exclude_person=None, reference_frame=None, model=None))]
#[allow(clippy::too_many_arguments)]
fn apply_video<'py>(
    py: Python<'py>,
    video: PathBuf,
    teeth: Option<PathBuf>,
    out: PathBuf,
    timing: Option<PathBuf>,
    lips: Option<PathBuf>,
    tongue: Option<PathBuf>,
    preset: &str,
    side_by_side: bool,
    progress: Option<Bound<'py, PyAny>>,
    transcript: Option<String>,
    exclude_person: Option<String>,
    reference_frame: Option<usize>,
    model: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = Preset::from_name(preset).map_err(py_err)?.settings();
    let flag = Arc::new(AtomicBool::new(false));
    let mut job = ApplyJob::new(&video, &out)
        .side_by_side(side_by_side)
        .settings(settings)
        .cancel(flag.clone());
    job.teeth = teeth;
    job.timing = timing;
    job.lips = lips;
    job.tongue = tongue;
    job.transcript = transcript;
    job.exclude_person = exclude_person;
    job.reference_frame = reference_frame;
    job.model = model;
    let report = detached(py, progress.as_ref(), |cancel, report| {
        apply::run(&job, &mut |p| {
            report(p.done, p.total);
            if cancel.load(Ordering::Relaxed) {
                flag.store(true, Ordering::Relaxed);
            }
        })
    })?;
    let d = PyDict::new(py);
    d.set_item("frames", report.frames)?;
    d.set_item("teeth_frames", report.teeth_frames)?;
    d.set_item("tongue_frames", report.tongue_frames)?;
    d.set_item("frames_without_face", report.frames_without_face)?;
    d.set_item("notes", report.notes)?;
    Ok(d)
}

/// The filter on frames in memory (see the Python `innermouth.Filter`).
#[pyclass(module = "innermouth._innermouth")]
struct Filter {
    inner: Mutex<FrameFilter>,
}

fn image_of(data: &[u8], height: u32, width: u32) -> PyResult<RgbImage> {
    RgbImage::from_raw(width, height, data.to_vec()).ok_or_else(|| {
        invalid(format!(
            "a frame of {} bytes is not {height} x {width} x 3",
            data.len()
        ))
    })
}

#[pymethods]
impl Filter {
    #[new]
    #[pyo3(signature = (teeth, lips, fps, timing=None, tongue=None, preset="default", frames=None, exclude_person=None, model=None, timing_format="auto"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        teeth: Option<PathBuf>,
        lips: Option<PathBuf>,
        fps: f64,
        timing: Option<PathBuf>,
        tongue: Option<PathBuf>,
        preset: &str,
        frames: Option<u64>,
        exclude_person: Option<String>,
        model: Option<PathBuf>,
        timing_format: &str,
    ) -> PyResult<Self> {
        let settings = Preset::from_name(preset).map_err(py_err)?.settings();
        let format = Format::from_name(timing_format).map_err(py_err)?;
        let filter = py
            .detach(|| {
                let mut inputs = FilterInputs::default().anchoring(Anchoring::AsTheyCome);
                if let Some(t) = teeth {
                    inputs = inputs.teeth(t);
                }
                if let Some(l) = lips {
                    inputs = inputs.lips(l);
                }
                if let Some(t) = tongue {
                    inputs = inputs.tongue(t);
                }
                if let Some(p) = exclude_person {
                    inputs = inputs.exclude_person(p);
                }
                if let Some(m) = model {
                    inputs = inputs.model(m);
                }
                if let Some(t) = timing {
                    inputs = inputs.timeline(timing::load(&t, format, fps)?);
                }
                FrameFilter::open(&inputs, &settings, fps, frames)
            })
            .map_err(py_err)?;
        Ok(Filter {
            inner: Mutex::new(filter),
        })
    }

    /// Anchors the teeth on the closed-mouth frames among `frames` (H x W
    /// x 3 RGB bytes each); `source` names them in errors.
    #[pyo3(signature = (frames, height, width, reference_frame=None, source="the reference frames"))]
    fn anchor_on(
        &self,
        py: Python<'_>,
        frames: Vec<Vec<u8>>,
        height: u32,
        width: u32,
        reference_frame: Option<usize>,
        source: &str,
    ) -> PyResult<Option<String>> {
        let images = frames
            .iter()
            .map(|f| image_of(f, height, width))
            .collect::<PyResult<Vec<_>>>()?;
        let source = PathBuf::from(source);
        py.detach(|| {
            self.inner.lock().expect("not poisoned").anchor_on_frames(
                &images,
                reference_frame,
                &source,
            )
        })
        .map_err(py_err)
    }

    /// Filters the next frame of the stream (H x W x 3 RGB bytes) and gives
    /// the filtered bytes, with whether teeth and a tongue were inserted and
    /// why the frame could not be rendered (it then passes through).
    fn process<'py>(
        &self,
        py: Python<'py>,
        frame: &[u8],
        height: u32,
        width: u32,
    ) -> PyResult<(Bound<'py, PyByteArray>, bool, bool, Option<String>)> {
        let mut img = image_of(frame, height, width)?;
        let outcome = py
            .detach(|| self.inner.lock().expect("not poisoned").process(&mut img))
            .map_err(py_err)?;
        Ok((
            PyByteArray::new(py, img.as_raw()),
            outcome.teeth,
            outcome.tongue.is_some(),
            outcome.failed,
        ))
    }

    /// What the user should be told about the inputs.
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.lock().expect("not poisoned").notes().to_vec()
    }

    /// Frames given so far.
    #[getter]
    fn frames(&self) -> u64 {
        self.inner.lock().expect("not poisoned").frames()
    }
}

/// Every face in an image (H x W x 3 RGB bytes), largest first: a list of
/// dicts with `box` (left, top, right, bottom, inclusive) and `landmarks`
/// (68 (x, y) points in dlib's order).
#[pyfunction]
#[pyo3(signature = (image, height, width, model=None))]
fn landmarks<'py>(
    py: Python<'py>,
    image: &[u8],
    height: u32,
    width: u32,
    model: Option<PathBuf>,
) -> PyResult<Bound<'py, PyList>> {
    let img = image_of(image, height, width)?;
    faces_of(py, img, model)
}

/// [`landmarks`] of a PNG or JPEG file.
#[pyfunction]
#[pyo3(signature = (path, model=None))]
fn landmarks_of_file<'py>(
    py: Python<'py>,
    path: PathBuf,
    model: Option<PathBuf>,
) -> PyResult<Bound<'py, PyList>> {
    let img = innermouth::raster::read_rgb(&path).map_err(py_err)?;
    faces_of(py, img, model)
}

fn faces_of(py: Python<'_>, img: RgbImage, model: Option<PathBuf>) -> PyResult<Bound<'_, PyList>> {
    let faces = py
        .detach(|| -> innermouth::Result<_> {
            let mut dlib = DlibLandmarks::new(model.as_deref())?;
            Ok(dlib.faces(&img))
        })
        .map_err(py_err)?;
    let out = PyList::empty(py);
    for f in faces {
        let d = PyDict::new(py);
        let b = f.face_box;
        d.set_item("box", (b.left, b.top, b.right, b.bottom))?;
        let points: Vec<(f32, f32)> = f.landmarks.0.iter().map(|p| (p.x, p.y)).collect();
        d.set_item("landmarks", points)?;
        out.append(d)?;
    }
    Ok(out)
}

/// Builds a lip database from talking videos (`innermouth db lip build`).
#[pyfunction]
#[pyo3(signature = (videos, out, persons=None, model=None, progress=None))]
fn build_lip_db<'py>(
    py: Python<'py>,
    videos: Vec<PathBuf>,
    out: PathBuf,
    persons: Option<Vec<String>>,
    model: Option<PathBuf>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use innermouth::db::lips::{self, LipBuildOptions, LipSource};
    let sources = LipSource::for_videos(&videos, &persons.unwrap_or_default()).map_err(py_err)?;
    let report = detached(py, progress.as_ref(), |cancel, report| {
        let detector = DlibLandmarks::new(model.as_deref())?;
        let mut done_before = 0;
        let mut current = 0;
        let mut last = 0;
        lips::build_lip_db(
            &sources,
            &out,
            &LipBuildOptions::default(),
            detector,
            |vi, done, _| {
                if vi != current {
                    done_before += last;
                    current = vi;
                }
                last = done;
                report(done_before + done, None);
            },
        )
        .and_then(|r| {
            if cancel.load(Ordering::Relaxed) {
                Err(innermouth::Error::Cancelled)
            } else {
                Ok(r)
            }
        })
    })?;
    let d = PyDict::new(py);
    d.set_item("entries", report.summary.entries)?;
    d.set_item("bytes", report.summary.file_len)?;
    let per_video = PyList::empty(py);
    for v in &report.videos {
        let e = PyDict::new(py);
        e.set_item("video", &v.video)?;
        e.set_item("person", &v.person)?;
        e.set_item("frames", v.frames)?;
        e.set_item("kept", v.kept)?;
        e.set_item("no_face", v.no_face)?;
        e.set_item("blurred", v.blurred)?;
        e.set_item("duplicates", v.duplicates)?;
        per_video.append(e)?;
    }
    d.set_item("videos", per_video)?;
    Ok(d)
}

/// Runs the command line with `argv` (the program name first) and gives
/// its exit code.
#[pyfunction]
fn main(py: Python<'_>, argv: Vec<OsString>) -> u8 {
    py.detach(|| app::main(argv))
}

/// The preset names.
#[pyfunction]
fn presets() -> Vec<&'static str> {
    Preset::ALL.iter().map(|(n, _)| *n).collect()
}

#[pymodule]
fn _innermouth(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("NoFaceError", py.get_type::<NoFaceError>())?;
    m.add("MissingToolError", py.get_type::<MissingToolError>())?;
    m.add_function(wrap_pyfunction!(apply_video, m)?)?;
    m.add_function(wrap_pyfunction!(landmarks, m)?)?;
    m.add_function(wrap_pyfunction!(landmarks_of_file, m)?)?;
    m.add_function(wrap_pyfunction!(build_lip_db, m)?)?;
    m.add_function(wrap_pyfunction!(main, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_class::<Filter>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
