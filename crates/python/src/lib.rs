//! The stickslip engine as the Python module `stickslip._stickslip`. The package's
//! `stickslip/__init__.py` is the interface users call (`run`, `simulate`, `validate`);
//! this module does the work with the study crate's own functions, so a study run from
//! Python is the command line's study, bit for bit, and its tables are the files the
//! command line writes.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use stickslip_study::{Mode, Override, Plan, Provenance, Ran, ResultsDir, RunConfig, StudyError, Table};

/// How often the waiting thread looks for Ctrl-C while a run goes on without the GIL.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// `git describe` of the checkout the package was built from, if it was.
fn build() -> Option<String> {
    Some(env!("STICKSLIP_BUILD")).filter(|b| !b.is_empty()).map(str::to_string)
}

/// The library's error as `stickslip.StudyError` (defined in the package's Python, so
/// that it has one definition): the message as the command line prints it, the field
/// path of invalid input, and whether it is invalid input (the command line's exit
/// status 2) rather than a failure to run (1).
fn study_error(py: Python<'_>, e: &StudyError) -> PyErr {
    error_with(py, e, false)
}

/// [`study_error`] for a call given `out=` (the error names `out`, not the study's
/// `output.dir`, as the command line names `--out`). An override's error names the
/// override as Python gives it (`set['bit.friction']`, field `bit.friction`), not the
/// command line's `--set`.
fn error_with(py: Python<'_>, e: &StudyError, out_given: bool) -> PyErr {
    let field = match e {
        StudyError::Invalid { path, .. } if !path.is_empty() => {
            Some(path.strip_prefix("--set ").unwrap_or(path).to_string())
        }
        _ => None,
    };
    let mut text = message(e);
    if let Some(rest) = text.strip_prefix("--set ") {
        let (path, rest) = rest.split_once(": ").unwrap_or((rest, ""));
        text = format!("set['{path}']: {rest}");
    } else if let Some(rest) = text.strip_prefix("--set: ") {
        text = format!("set: {rest}");
    }
    if out_given && let Some(rest) = text.strip_prefix("output.dir: ") {
        text = format!("out: {rest}");
    }
    let made = py
        .import("stickslip")
        .and_then(|m| m.getattr("StudyError"))
        .and_then(|class| class.call1((text, field, e.is_invalid())));
    match made {
        Ok(error) => PyErr::from_value(error),
        Err(why) => why,
    }
}

/// The library's message with what to do in Python, as the command line adds its flags.
fn message(e: &StudyError) -> String {
    let text = e.to_string();
    match e {
        StudyError::InUse { .. } => format!("{text}: wait for it to finish, or choose another out"),
        StudyError::Foreign { .. } => format!("{text}; choose another out (or move them away)"),
        StudyError::OtherStudy { .. } => format!("{text}; force=True starts over, or choose another out"),
        StudyError::Interrupted { .. } => format!("{text}: resume=True finishes it, force=True starts over"),
        StudyError::Unfinished { .. } => format!("{text}: finish it with the same run(..., resume=True)"),
        StudyError::JournalWithoutIdentity { .. } => {
            format!("{text}; they are kept: force=True discards them")
        }
        StudyError::Incomplete { .. } => format!("{text}; run again with resume=True"),
        StudyError::JournalFailed { .. } => format!("{text} (resume=True continues once it can be written)"),
        _ => text,
    }
}

/// The plan of a study given as a path, as the text of a dict (its relative paths from
/// the working directory) or not at all (the default model alone), with `set`'s
/// overrides, each a field path and its value as JSON text.
/// The lane width that `STICKSLIP_LANES` forces, checked as the command line checks it.
fn lanes(py: Python<'_>) -> PyResult<()> {
    match stickslip_dynamics::forced_lane_width() {
        Ok(_) => Ok(()),
        Err(e) => Err(study_error(py, &StudyError::invalid(e.path, e.message))),
    }
}

fn plan(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    set: Vec<(String, String)>,
) -> PyResult<Plan> {
    let overrides: Vec<Override> = set
        .iter()
        .map(|(field, value)| Override::parse(&format!("{field}={value}")))
        .collect::<Result<_, _>>()
        .map_err(|e| study_error(py, &e))?;
    let study = match (path, text) {
        (Some(path), _) => stickslip_study::load_with(Some(Path::new(&path)), &overrides),
        (None, Some(text)) => stickslip_study::load_text(&text, Path::new(""), &overrides),
        (None, None) => stickslip_study::load_with(None, &overrides),
    };
    study.and_then(Plan::new).map_err(|e| study_error(py, &e))
}

/// Where the run's thread leaves its answer for the thread that waits on it.
struct Slot<T> {
    answer: Mutex<Option<T>>,
    ready: Condvar,
}

impl<T> Slot<T> {
    fn new() -> Slot<T> {
        Slot { answer: Mutex::new(None), ready: Condvar::new() }
    }

    fn put(&self, answer: T) {
        *self.answer.lock().unwrap_or_else(|e| e.into_inner()) = Some(answer);
        self.ready.notify_all();
    }

    /// The answer, if it comes within `timeout`.
    fn take(&self, timeout: Duration) -> Option<T> {
        let answer = self.answer.lock().unwrap_or_else(|e| e.into_inner());
        let (mut answer, _) = self
            .ready
            .wait_timeout_while(answer, timeout, |a| a.is_none())
            .unwrap_or_else(|e| e.into_inner());
        answer.take()
    }
}

/// Waits for the run's answer without the GIL, looking for Ctrl-C between waits. The
/// first Ctrl-C sets `cancel` (no sample starts after it; what ran is journaled) and the
/// wait goes on until the run has stopped; a second one returns at once, leaving the run
/// to stop on its own. Returns the answer and the KeyboardInterrupt, if there was one.
fn wait<T: Send>(
    py: Python<'_>,
    slot: &Slot<T>,
    worker: &std::thread::JoinHandle<()>,
    cancel: &AtomicBool,
) -> PyResult<(T, Option<PyErr>)> {
    let mut interrupted = None;
    loop {
        if let Some(answer) = py.detach(|| slot.take(SIGNAL_POLL)) {
            return Ok((answer, interrupted));
        }
        if worker.is_finished() {
            // It ended without an answer: it panicked (its message is on standard error).
            return Err(PyRuntimeError::new_err(
                "the run's thread ended without an answer (see standard error)",
            ));
        }
        if let Err(e) = py.check_signals() {
            if interrupted.is_some() {
                return Err(e);
            }
            cancel.store(true, Ordering::SeqCst);
            interrupted = Some(e);
        }
    }
}

/// Runs a study as `stickslip run` does, on its own thread, the GIL released: returns
/// the results directory and the run's warnings and notes. `command` is what provenance
/// records as the command line.
#[pyfunction]
#[pyo3(signature = (path, text, set, out, threads, resume, force, figures, command))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    set: Vec<(String, String)>,
    out: Option<String>,
    threads: usize,
    resume: bool,
    force: bool,
    figures: bool,
    command: Vec<String>,
) -> PyResult<(String, Vec<String>)> {
    let plan = plan(py, path, text, set)?;
    lanes(py)?;
    let out_given = out.is_some();
    let boundary = plan.is_boundary();
    let cancel = Arc::new(AtomicBool::new(false));
    let config = RunConfig {
        out: out.map(PathBuf::from),
        threads,
        mode: if resume {
            Mode::Resume
        } else if force {
            Mode::Force
        } else {
            Mode::New
        },
        provenance: Some(Provenance::start(command, build())),
        cancel: Some(Arc::clone(&cancel)),
        ..RunConfig::default()
    };
    let slot = Arc::new(Slot::new());
    let answer = Arc::clone(&slot);
    let worker = std::thread::Builder::new()
        .name("stickslip-run".to_string())
        .spawn(move || answer.put(stickslip_study::run(&plan, &config, &stickslip_study::Silent)))
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the run's thread: {e}")))?;
    let (ran, interrupted) = wait(py, &slot, &worker, &cancel)?;
    let (dir, mut notes) = match ran {
        Err(StudyError::Cancelled { done, total, dir }) => {
            let safe = stickslip_study::safe_in_journal(done, total, boundary);
            return Err(PyKeyboardInterrupt::new_err(format!(
                "stopped by Ctrl-C: {safe} in the journal of {}; continue with the same stickslip.run(..., resume=True)",
                dir.display()
            )));
        }
        Err(e) => return Err(error_with(py, &e, out_given)),
        Ok(Ran::AlreadyComplete(dir)) => (dir, Vec::new()),
        Ok(Ran::Finished(report)) => {
            let mut notes = report.notes;
            notes.extend(report.warnings);
            if let Some((sample, reason)) = &report.first_failure {
                notes.push(format!(
                    "{} of {} samples failed (first: sample {sample}: {reason}); see the `status` and `error` columns \
                     of runs",
                    report.failed, report.samples
                ));
            }
            (report.out_dir, notes)
        }
    };
    if interrupted.is_some() {
        return Err(PyKeyboardInterrupt::new_err(format!(
            "stopped by Ctrl-C: the study's tables in {} are complete; its figures and report may not be",
            dir.display()
        )));
    }
    if figures {
        let drawn = py.detach(|| {
            let drawn = stickslip_plot::plot_study(&dir, &stickslip_plot::PlotOptions::default())?;
            let report = stickslip_plot::write_report(&dir)?;
            Ok::<_, stickslip_plot::PlotError>((drawn, report))
        });
        match drawn {
            Ok((drawn, report)) => {
                notes.extend(drawn.skipped);
                notes.extend(report.err());
            }
            Err(stickslip_plot::PlotError::Study(e)) => return Err(study_error(py, &e)),
            Err(e) => return Err(PyRuntimeError::new_err(e.to_string())),
        }
    }
    Ok((dir.display().to_string(), notes))
}

/// One sample as `stickslip simulate` gives it: its report as JSON text, and its time
/// series written to `series` (a .parquet path) when one is asked for.
#[pyfunction]
#[pyo3(signature = (path, text, set, sample, series))]
fn simulate(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    set: Vec<(String, String)>,
    sample: u64,
    series: Option<String>,
) -> PyResult<String> {
    let mut plan = plan(py, path, text, set)?;
    lanes(py)?;
    if plan.calibration.is_some() {
        let e = StudyError::invalid(
            "calibration",
            "`simulate` takes a study of samples; a calibration draws its runs from the runs before them",
        );
        return Err(study_error(py, &e));
    }
    if sample >= plan.samples() {
        let e = StudyError::invalid(
            "sample",
            format!("sample {sample} does not exist: the study has samples 0 to {}", plan.samples() - 1),
        );
        return Err(study_error(py, &e));
    }
    plan.timeseries = if series.is_some() { vec![sample] } else { Vec::new() };
    let outcome = py.detach(|| stickslip_study::run_sample(&plan, sample));
    if let (Some(path), Some(ts)) = (&series, &outcome.timeseries) {
        stickslip_study::write_timeseries(ts, outcome.sample, Path::new(path))
            .map_err(|e| study_error(py, &e))?;
    }
    Ok(outcome.report(&plan).to_string())
}

/// What `stickslip validate --json` prints, as JSON text, or the study's error.
#[pyfunction]
#[pyo3(signature = (path, text, set))]
fn validate(
    py: Python<'_>,
    path: Option<String>,
    text: Option<String>,
    set: Vec<(String, String)>,
) -> PyResult<String> {
    let plan = plan(py, path, text, set)?;
    Ok(stickslip_study::validation(&plan, stickslip_study::default_threads()).to_string())
}

/// The final tables of the results directory `dir`: each table's name and file.
#[pyfunction]
fn tables(py: Python<'_>, dir: String) -> PyResult<Vec<(String, String)>> {
    let (results, _) = ResultsDir::open(Path::new(&dir)).map_err(|e| study_error(py, &e))?;
    Ok(Table::ALL
        .iter()
        .filter(|t| results.has(**t))
        .map(|t| (t.stem().to_string(), results.table_path(*t).display().to_string()))
        .collect())
}

#[pymodule]
fn _stickslip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", stickslip_dynamics::VERSION)?;
    m.add("build", build())?;
    m.add("TABLES", Table::ALL.iter().map(|t| t.stem()).collect::<Vec<_>>())?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(tables, m)?)?;
    Ok(())
}
