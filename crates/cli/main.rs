//! The `stickslip` command: run, validate and simulate studies, print the study schema.
//!
//! Exit status: 0 when the study ran (failed samples are rows, and their count is
//! printed), 2 when the input is invalid (nothing is written), 130 or 143 when SIGINT
//! or SIGTERM stopped a run (its journal kept), 1 for anything else.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use stickslip_study::{Mode, Plan, Ran, ResultsDir, StudyError};

#[derive(Parser)]
#[command(
    name = "stickslip",
    version,
    about = "Drill-string stick-slip studies: the coupled axial-torsional model of Tian, Xiong and Liu, on every core, Parquet out"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Formats `export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormat {
    /// Comma-separated values with a header row.
    Csv,
}

#[derive(Subcommand)]
enum Command {
    /// Expand a study, run every sample on N threads, write the tables.
    Run {
        /// The study file (JSON).
        study: PathBuf,
        /// Override a field of the study: PATH=VALUE, VALUE as JSON (a bare word is a
        /// string), PATH as in the file (`simulation.elements`, `grid.table.speed_rpm`) or
        /// the model's (`bit.friction`); repeatable. Part of the study and its identity.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Output directory (default: the study's output.dir, else results/<name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Threads (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        threads: Option<u32>,
        /// No progress bar and no summary lines, only failures and errors (the figures
        /// and report.html are drawn all the same; --no-plot leaves them out).
        #[arg(long)]
        quiet: bool,
        /// Finish an interrupted run from its journal, without recomputing finished samples.
        #[arg(long)]
        resume: bool,
        /// Discard the results or journal in the output directory and start over.
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Run only shard K of N (samples with index % N == K), into DIR/shard-K-of-N/.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Stop at the first failed sample (exit status 1).
        #[arg(long)]
        fail_fast: bool,
        /// Do not draw the figures at the end.
        #[arg(long)]
        no_plot: bool,
        /// Seconds between journal writes, at the latest (a positive number up to 1e6).
        #[arg(long, env = "STICKSLIP_JOURNAL_INTERVAL_S", default_value_t = 2.0, value_parser = journal_seconds)]
        journal_interval_s: f64,
    },
    /// Draw the figures of a finished study into DIR/figures/ (PNG and SVG).
    Plot {
        /// The study's output directory.
        dir: PathBuf,
        /// Also draw the map of this summary column, as map-<column>.png beside the study's
        /// own map (e.g. severity_p95; `severity` means severity_mean).
        #[arg(long)]
        metric: Option<String>,
        /// Draw only the time series figure of this sample, as figures/sample-I.png and
        /// .svg: its kept series, or its run again (the same series, bit for bit).
        #[arg(long, conflicts_with = "metric")]
        sample: Option<u64>,
    },
    /// Write DIR/report.html: one self-contained page with the study, its figures, the
    /// summary, the sensitivity and failures, and how it was made (`run` writes it too).
    Report {
        /// The study's output directory.
        dir: PathBuf,
    },
    /// Numerical error bars for a finished study: rerun the first K replicates of every
    /// grid point at L refinements (elements x2 each, and dt /2 with --dt), and write
    /// DIR/convergence.parquet and the summary's <metric>_discretisation_error columns.
    Converge {
        /// The study's output directory.
        dir: PathBuf,
        /// Replicates per grid point to rerun (the first ones).
        #[arg(long, default_value_t = 1)]
        samples: u64,
        /// Refinements beyond the study's own discretisation (2: three levels).
        #[arg(long, default_value_t = 2)]
        levels: u32,
        /// Halve the time step with each refinement as well.
        #[arg(long)]
        dt: bool,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<u32>,
    },
    /// Combine the shard directories of a study into its tables.
    Merge {
        /// The shard directories (DIR/shard-K-of-N), all N of them.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the merged tables (default: the directory holding the shards).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write every sample's index, grid point, replicate, design position and parameter
    /// values without running anything (to FILE, .parquet or .csv, or as CSV on stdout),
    /// and print the estimated run time.
    Design {
        /// The study file (JSON).
        study: PathBuf,
        /// Override a field of the study: PATH=VALUE, VALUE as JSON (a bare word is a
        /// string), PATH as in the file (`simulation.elements`, `grid.table.speed_rpm`) or
        /// the model's (`bit.friction`); repeatable. Part of the study and its identity.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// The design table, .parquet or .csv (default: CSV on stdout).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Threads the estimate assumes (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        threads: Option<u32>,
    },
    /// Write the tables of a finished study as CSV: runs, summary, sensitivity and the
    /// time series (into DIR/csv/ unless --out).
    Export {
        /// The study's output directory.
        dir: PathBuf,
        /// The format (CSV, through polars' writer).
        #[arg(long, value_enum, default_value_t = ExportFormat::Csv)]
        format: ExportFormat,
        /// Where to write (default: DIR/csv/).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print shell completions (bash, zsh, fish, elvish or powershell): for example
    /// `stickslip completions bash > ~/.local/share/bash-completion/completions/stickslip`.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Check a study file; print the number of samples and the steps to simulate.
    Validate {
        /// The study file (JSON).
        study: PathBuf,
        /// Print one JSON object on stdout (on invalid input, `{"valid": false, "error": ...}`).
        #[arg(long)]
        json: bool,
        /// Override a field of the study: PATH=VALUE, VALUE as JSON (a bare word is a
        /// string), PATH as in the file (`simulation.elements`, `grid.table.speed_rpm`) or
        /// the model's (`bit.friction`); repeatable. Part of the study and its identity.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Run one sample: its metrics as JSON on stdout, its time series to FILE.
    Simulate {
        /// The study file (JSON); without one, the default model (with its `--set`s).
        study: Option<PathBuf>,
        /// Override a field of the study: PATH=VALUE, VALUE as JSON (a bare word is a
        /// string), PATH as in the file (`simulation.elements`, `grid.table.speed_rpm`) or
        /// the model's (`bit.friction`); repeatable. Part of the study and its identity.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Sample index.
        #[arg(long, default_value_t = 0)]
        sample: u64,
        /// The sample's time series: a table (.parquet or .csv), or its figure (.png or
        /// .svg, as `plot` draws a kept series).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the JSON Schema of the study file.
    Schema,
    /// Print the shape of a finished study's tables and its summary per grid point.
    Inspect {
        /// The study's output directory.
        dir: PathBuf,
        /// Print one JSON object instead: every table's file and shape, the summary (and
        /// boundary, or calibration) rows by column name, the identity and provenance.
        #[arg(long)]
        json: bool,
    },
}

/// An error that knows its exit status.
enum Failure {
    Invalid(String),
    Other(anyhow::Error),
    /// Stopped by a signal: the message, and the exit status (128 + the signal).
    Signal(String, u8),
}

/// Flags that SIGINT and SIGTERM set: the first asks the run to stop (no sample starts
/// after it; what ran is journaled); a second one of either ends the process at once.
struct Signals {
    any: std::sync::Arc<std::sync::atomic::AtomicBool>,
    term: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Signals {
    fn install() -> anyhow::Result<Signals> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        let any = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let term = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        for signal in [SIGINT, SIGTERM] {
            // The shutdown goes first: armed by the first signal, it ends the second.
            flag::register_conditional_shutdown(signal, 128 + signal, std::sync::Arc::clone(&any))?;
            flag::register(signal, std::sync::Arc::clone(&any))?;
        }
        flag::register(SIGTERM, std::sync::Arc::clone(&term))?;
        Ok(Signals { any, term })
    }

    /// The signal's name and the exit status it calls for.
    fn caught(&self) -> (&'static str, u8) {
        if self.term.load(std::sync::atomic::Ordering::SeqCst) { ("SIGTERM", 143) } else { ("SIGINT", 130) }
    }
}

/// The library's message with what to do on the command line: which flag to use.
fn message(e: &StudyError) -> String {
    let text = e.to_string();
    match e {
        StudyError::BadShard(_) => format!("--shard: {text}"),
        StudyError::Threads { .. } => format!("--threads: {text}"),
        StudyError::TableFormat(_) => format!("--out: {text}"),
        StudyError::InUse { .. } => format!("{text}: wait for it to finish, or choose another --out"),
        StudyError::Foreign { .. } => format!("{text}; choose another --out (or move them away)"),
        StudyError::OtherStudy { .. } => format!("{text}; use --force to start over, or another --out"),
        StudyError::Interrupted { .. } => format!("{text}: --resume to finish it, --force to start over"),
        StudyError::Unfinished { .. } => format!("{text}: finish it with the same `run` and --resume"),
        StudyError::JournalWithoutIdentity { .. } => {
            format!("{text}; they are kept: --force discards them and starts over")
        }
        StudyError::FailFast { .. } => {
            format!("{text} (stopped by --fail-fast; the journal keeps what ran, --resume continues)")
        }
        StudyError::Incomplete { .. } => format!("{text}; run again with --resume"),
        StudyError::JournalFailed { .. } => format!("{text} (--resume continues once it can be written)"),
        _ => text,
    }
}

impl From<StudyError> for Failure {
    fn from(e: StudyError) -> Self {
        if e.is_invalid() {
            Failure::Invalid(message(&e))
        } else {
            Failure::Other(anyhow::anyhow!(message(&e)))
        }
    }
}

impl From<stickslip_plot::PlotError> for Failure {
    fn from(e: stickslip_plot::PlotError) -> Self {
        match e {
            stickslip_plot::PlotError::NoSuchMetric { .. } => Failure::Invalid(e.to_string()),
            stickslip_plot::PlotError::Study(e) => Failure::from(e),
            e => Failure::Other(e.into()),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

fn plan(path: Option<&Path>, set: &[String]) -> Result<Plan, Failure> {
    let overrides: Vec<stickslip_study::Override> =
        set.iter().map(|o| stickslip_study::Override::parse(o)).collect::<Result<_, _>>()?;
    let study = stickslip_study::load_with(path, &overrides)?;
    Ok(Plan::new(study)?)
}

/// Whether the progress bar shows: not with `--quiet`, not off a terminal, and not under
/// CI (the variable `CI` set to anything but the empty string).
fn progress_visible(quiet: bool, terminal: bool, ci: Option<&std::ffi::OsStr>) -> bool {
    !quiet && terminal && ci.is_none_or(|v| v.is_empty())
}

/// The time left, from the samples done so far at their mean rate; none until a second
/// has passed and 2% of the samples (at least one) are done, since the first samples
/// also pay for the start-up and an estimate from them is no guide.
fn eta_text(done: u64, total: u64, elapsed_s: f64) -> String {
    let enough = done >= (total / 50).max(1) && elapsed_s >= 1.0;
    if !enough || done == 0 {
        return "ETA -".to_string();
    }
    let left = (total.saturating_sub(done)) as f64 * elapsed_s / done as f64;
    format!("ETA {}", duration(left))
}

/// Samples per second, with as many decimals as the rate needs (two below 1 per second,
/// one below 100, none above).
fn rate_text(done: u64, elapsed_s: f64) -> String {
    if elapsed_s <= 0.0 || done == 0 {
        return "- samples/s".to_string();
    }
    let rate = done as f64 / elapsed_s;
    match rate {
        r if r < 1.0 => format!("{r:.2} samples/s"),
        r if r < 100.0 => format!("{r:.1} samples/s"),
        r => format!("{r:.0} samples/s"),
    }
}

fn progress_bar(total: u64, quiet: bool) -> ProgressBar {
    let ci = std::env::var_os("CI");
    if !progress_visible(quiet, std::io::stderr().is_terminal(), ci.as_deref()) {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} samples  {rate}  {left}")
            .expect("a valid template")
            .with_key("rate", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&rate_text(s.pos(), s.elapsed().as_secs_f64()));
            })
            .with_key("left", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let total = s.len().unwrap_or(s.pos());
                let _ = w.write_str(&eta_text(s.pos(), total, s.elapsed().as_secs_f64()));
            })
            .progress_chars("=> "),
    );
    bar
}

struct RunArgs<'a> {
    study: &'a Path,
    set: &'a [String],
    out: Option<&'a Path>,
    threads: Option<u32>,
    quiet: bool,
    resume: bool,
    force: bool,
    shard: Option<&'a str>,
    fail_fast: bool,
    no_plot: bool,
    journal_interval_s: f64,
}

/// The journal interval, s: a positive finite number up to 1e6 (a bad value is an
/// error, never ignored; 1e300 once overflowed a Duration and panicked).
fn journal_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s <= 1e6 => Ok(s),
        Ok(s) => Err(format!("must be a positive number of seconds up to 1e6, got {s:e}")),
        Err(_) => Err(format!("must be a positive number of seconds up to 1e6, got `{text}`")),
    }
}

/// What the command line shows of a run: the header and the progress bar.
struct Watch<'a> {
    plan: &'a Plan,
    shard: Option<stickslip_study::Shard>,
    quiet: bool,
    bar: std::sync::OnceLock<ProgressBar>,
}

impl stickslip_study::Progress for Watch<'_> {
    fn begin(&self, begin: &stickslip_study::Begin) {
        let plan = self.plan;
        warn(begin.notes);
        if !self.quiet && plan.calibration.is_some() {
            eprintln!(
                "stickslip {}: calibration `{}`: at most {} runs of {} steps, on {} threads -> {}",
                stickslip_dynamics::VERSION,
                plan.study.name,
                begin.samples,
                plan.steps_per_sample(),
                begin.threads,
                begin.dir.display()
            );
            if begin.done > 0 {
                eprintln!("resuming: {} runs are already in the journal", begin.done);
            }
        } else if !self.quiet {
            let part = self.shard.map_or(String::new(), |s| {
                format!(" (shard {}/{}: {} of them)", s.index, s.count, begin.samples)
            });
            eprintln!(
                "stickslip {}: study `{}`: {} samples{part} ({} grid point(s) x {} replicate(s)), {} steps each, on {} threads -> {}",
                stickslip_dynamics::VERSION,
                plan.study.name,
                plan.samples(),
                plan.grid_points,
                plan.replicates,
                plan.steps_per_sample(),
                begin.threads,
                begin.dir.display()
            );
            if begin.done > 0 {
                eprintln!("resuming: {} of {} samples are already in the journal", begin.done, begin.samples);
            }
        }
        let _ = self.bar.set(progress_bar(begin.samples - begin.done, self.quiet));
    }

    fn sample(&self) {
        if let Some(bar) = self.bar.get() {
            bar.inc(1);
        }
    }

    fn more(&self, runs: u64) {
        if let Some(bar) = self.bar.get() {
            bar.inc_length(runs);
        }
    }
}

/// The exact command that continues this run: the program as invoked, its own arguments, every flag kept
/// (`--threads`, `--no-plot`, `--journal-interval-s`, ...), `--force` and `--resume`
/// dropped, `--resume` added, each quoted for a POSIX shell where it needs it.
fn resume_command() -> String {
    let args = std::env::args().skip(1).filter(|a| a != "--force" && a != "--resume");
    // The program as it was invoked (`./target/release/stickslip`, say), so that the
    // line runs where `stickslip` is not on the PATH.
    let program = std::env::args().next().unwrap_or_else(|| "stickslip".to_string());
    let words: Vec<String> = std::iter::once(program).chain(args).chain(["--resume".to_string()]).collect();
    words.iter().map(|w| shell_quoted(w)).collect::<Vec<_>>().join(" ")
}

/// `word` as a POSIX shell reads it back: as it is when it holds only safe characters,
/// else in single quotes (a quote inside as '\'').
fn shell_quoted(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// An error about the output directory named by the flag that gave it, `--out`, when
/// it was given (the library names the study file's `output.dir`).
fn given_out(f: Failure, given: bool) -> Failure {
    const FIELD: &str = "output.dir: ";
    match f {
        Failure::Invalid(m) if given && m.starts_with(FIELD) => {
            Failure::Invalid(format!("--out: {}", &m[FIELD.len()..]))
        }
        Failure::Other(e) if given && e.to_string().starts_with(FIELD) => {
            Failure::Other(anyhow::anyhow!("--out: {}", &e.to_string()[FIELD.len()..]))
        }
        f => f,
    }
}

fn run(args: RunArgs) -> Result<(), Failure> {
    let expanding = std::time::Instant::now();
    let plan = plan(Some(args.study), args.set)?;
    let expand_time_s = expanding.elapsed().as_secs_f64();
    let shard = args.shard.map(stickslip_study::Shard::parse).transpose()?;
    let signals = Signals::install().context("installing the handlers of SIGINT and SIGTERM")?;
    let mode = match (args.resume, args.force) {
        (true, _) => Mode::Resume,
        (_, true) => Mode::Force,
        _ => Mode::New,
    };
    let config = stickslip_study::RunConfig {
        out: args.out.map(Path::to_path_buf),
        threads: args.threads.map_or(0, |t| t as usize),
        mode,
        shard,
        fail_fast: args.fail_fast,
        journal_interval: std::time::Duration::from_secs_f64(args.journal_interval_s),
        provenance: Some(provenance()),
        cancel: Some(std::sync::Arc::clone(&signals.any)),
    };
    let watch = Watch { plan: &plan, shard, quiet: args.quiet, bar: std::sync::OnceLock::new() };
    let ran = stickslip_study::run(&plan, &config, &watch);
    if let Some(bar) = watch.bar.get() {
        bar.finish_and_clear();
    }
    let ran = match ran {
        Err(StudyError::Cancelled { done, total, dir }) => {
            let (name, status) = signals.caught();
            let resume = resume_command();
            return Err(Failure::Signal(
                format!(
                    "stopped by {name}: {} in the journal of {}; continue with\n  {resume}",
                    stickslip_study::safe_in_journal(done, total, plan.is_boundary()),
                    dir.display()
                ),
                status,
            ));
        }
        other => other,
    };
    let report = match ran.map_err(|e| given_out(Failure::from(e), args.out.is_some()))? {
        Ran::AlreadyComplete(dir) => {
            eprintln!(
                "study `{}` is complete: {} holds its results; nothing to do (--force recomputes them)",
                plan.study.name,
                dir.display()
            );
            return Ok(());
        }
        Ran::Finished(report) => report,
    };
    // A signal during the final writes: they are whole now (the commit ran to its end);
    // say so and exit as the signal asks, drawing nothing more.
    let stopped = || {
        signals.any.load(std::sync::atomic::Ordering::SeqCst).then(|| {
            let (name, status) = signals.caught();
            Failure::Signal(
                format!(
                    "stopped by {name}: the study's tables in {} are complete; its figures and report may not \
                     be (`stickslip plot {0}` and `stickslip report {0}` draw them)",
                    report.out_dir.display()
                ),
                status,
            )
        })
    };
    if let Some(f) = stopped() {
        return Err(f);
    }
    if !args.quiet && plan.calibration.is_some() {
        eprintln!(
            "done: {} runs ({} now) in {:.1} s; wrote {}/runs.parquet, posterior.parquet, calibration.parquet, \
             predictive.parquet, study.json",
            report.samples,
            report.ran,
            report.wall_time_s,
            report.out_dir.display()
        );
        for line in &report.notes {
            eprintln!("{line}");
        }
    } else if !args.quiet {
        eprintln!(
            "done: {} samples in {:.1} s ({:.1} samples/s); wrote {}/{}, study.json",
            report.ran,
            report.wall_time_s,
            report.ran as f64 / report.wall_time_s.max(1e-9),
            report.out_dir.display(),
            written_tables(&report.out_dir).join(", ")
        );
        eprintln!(
            "study machinery: expansion {:.3} s, journal {:.3} s, tables {:.3} s ({:.2}% of the run)",
            expand_time_s,
            report.journal_time_s,
            report.finish_time_s,
            100.0 * (expand_time_s + report.journal_time_s + report.finish_time_s)
                / (expand_time_s + report.wall_time_s + report.finish_time_s).max(1e-9)
        );
    }
    if let (Some(b), Some(spec)) = (&report.boundary, &plan.study.boundary)
        && !args.quiet
    {
        eprintln!(
            "boundary: {} runs ({} scan, {} bisection); a grid at the tolerance ({} on {}) would have taken {} runs",
            b.scan + b.bisect,
            b.scan,
            b.bisect,
            spec.tolerance,
            spec.axis,
            b.grid_equivalent
        );
    }
    if let Some((sample, reason)) = &report.first_failure {
        eprintln!(
            "{} of {} samples failed (first: sample {sample}: {reason}); see the `status` and `error` columns of {}",
            report.failed,
            report.samples,
            report.runs_path.display()
        );
    }
    warn(&report.warnings);
    // A shard's figures come from the merged study.
    if !args.no_plot && shard.is_none() {
        plot(&report.out_dir, None, args.quiet)?;
        if let Some(f) = stopped() {
            return Err(f);
        }
        self::report(&report.out_dir, args.quiet)?;
    }
    stopped().map_or(Ok(()), Err)
}

/// The final tables a finished run wrote into `dir` (runs.parquet at least).
fn written_tables(dir: &Path) -> Vec<String> {
    match stickslip_study::ResultsDir::open(dir) {
        Ok((results, _)) => stickslip_study::Table::ALL
            .iter()
            .filter(|t| results.has(**t))
            .map(|t| format!("{}.parquet", t.stem()))
            .collect(),
        Err(_) => vec!["runs.parquet".to_string()],
    }
}

fn plot(dir: &Path, metric: Option<&str>, quiet: bool) -> Result<(), Failure> {
    let options = stickslip_plot::PlotOptions { metric: metric.map(str::to_string) };
    let drawn = stickslip_plot::plot_study(dir, &options)?;
    warn(&drawn.skipped);
    let files = drawn.files;
    if !quiet {
        // Each figure is written twice, as PNG and as SVG.
        let figures = files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")).count();
        let into = files.first().and_then(|f| f.parent()).unwrap_or(dir);
        let noun = if figures == 1 { "figure" } else { "figures" };
        eprintln!("drew {figures} {noun} (PNG and SVG) into {}", into.display());
    }
    Ok(())
}

fn plot_sample(dir: &Path, sample: u64) -> Result<(), Failure> {
    let drawn = stickslip_plot::plot_sample(dir, sample)?;
    warn(&drawn.skipped);
    if let Some(png) = drawn.files.iter().find(|f| f.extension().is_some_and(|e| e == "png")) {
        eprintln!("drew {} (and its SVG)", png.display());
    }
    Ok(())
}

fn report(dir: &Path, quiet: bool) -> Result<(), Failure> {
    match stickslip_plot::write_report(dir)? {
        Ok(path) if !quiet => eprintln!("wrote {}", path.display()),
        Ok(_) => {}
        Err(why) => warn(&[why]),
    }
    Ok(())
}

fn converge(dir: &Path, c: &stickslip_study::Convergence, threads: Option<u32>) -> Result<(), Failure> {
    let threads = threads.map_or_else(rayon_threads, |t| t as usize);
    let warnings = stickslip_study::converge(dir, c, threads)?;
    eprintln!(
        "reran {} replicate(s) per grid point at {} refinement(s){}; wrote {}/convergence.parquet and the summary's \
         discretisation errors",
        c.samples,
        c.levels,
        if c.dt { " of the mesh and the time step" } else { " of the mesh" },
        dir.display()
    );
    warn(&warnings);
    Ok(())
}

fn merge(dirs: &[PathBuf], out: Option<&Path>) -> Result<(), Failure> {
    let merged = stickslip_study::merge(dirs, out, Some(&provenance()))?;
    eprintln!(
        "merged {} shards: {} samples; wrote {}/runs.parquet, summary.parquet, study.json",
        dirs.len(),
        merged.samples,
        merged.dir.display()
    );
    warn(&merged.warnings);
    Ok(())
}

/// Prints what a reader of the tables should know, even with --quiet.
fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// The provenance record of this command, started now.
fn provenance() -> stickslip_study::Provenance {
    let build = Some(env!("STICKSLIP_BUILD")).filter(|b| !b.is_empty()).map(str::to_string);
    stickslip_study::Provenance::start(std::env::args().collect(), build)
}

/// The threads a study's pool gets by default, as rayon reports them (RAYON_NUM_THREADS
/// if set, else one per core).
fn rayon_threads() -> usize {
    stickslip_study::default_threads()
}

fn export(dir: &Path, out: Option<&Path>) -> Result<(), Failure> {
    let (results, _) = ResultsDir::open(dir)?;
    let target = out.map_or_else(|| results.csv_dir(), Path::to_path_buf);
    let files = stickslip_study::export_csv(&results, &target)?;
    eprintln!("wrote {} CSV files into {}", files.len(), target.display());
    Ok(())
}

/// The most rows `design` writes: a larger design is for `validate` to count.
const MAX_DESIGN_ROWS: u64 = 50_000_000;

/// Refuses a command that lists or runs samples of a calibration, which has none up
/// front: its proposals follow from the runs before them.
fn no_calibration(plan: &stickslip_study::Plan, command: &str) -> Result<(), Failure> {
    match plan.calibration {
        Some(_) => Err(Failure::Invalid(format!(
            "`{command}` takes a study of samples; a calibration draws its runs from the runs before them: \
             `validate` gives its budget, `run` runs it"
        ))),
        None => Ok(()),
    }
}

fn design(study: &Path, set: &[String], out: Option<&Path>, threads: Option<u32>) -> Result<(), Failure> {
    let plan = plan(Some(study), set)?;
    no_calibration(&plan, "design")?;
    let samples = plan.samples();
    if samples > MAX_DESIGN_ROWS {
        return Err(Failure::Invalid(format!(
            "the study has {samples} samples; `design` writes at most {MAX_DESIGN_ROWS} rows (`validate` counts any number)"
        )));
    }
    if let Some(path) = out {
        stickslip_study::check_table_format(path)?;
    }
    stickslip_study::write_design(&plan, out)?;
    let threads = threads.map_or_else(rayon_threads, |t| t as usize);
    let (least, most) = stickslip_study::estimate_s(&plan, threads);
    let counted = match plan.boundary_counts() {
        Some(b) => format!(
            "the {samples} scan runs known up front of a boundary study of {} lines, {} to {} runs in all",
            b.lines,
            b.fewest_runs * b.lines,
            b.most_runs * b.lines
        ),
        None => format!(
            "{samples} samples ({} grid point(s) x {} replicate(s))",
            plan.grid_points, plan.replicates
        ),
    };
    let estimate =
        if most > least { format!("{} to {}", duration(least), duration(most)) } else { duration(most) };
    eprintln!(
        "study `{}`: {counted}{}; estimated run time {estimate} on {threads} thread(s) \
         (at {} ns per element-step and {} ns per step, this machine class's benchmark: a guide, not a promise; \
         a run that searches for its steady state takes three windows to its cap)",
        plan.study.name,
        out.map_or(String::new(), |p| format!("; wrote {}", p.display())),
        stickslip_study::NS_PER_ELEMENT_STEP,
        stickslip_study::NS_PER_STEP,
    );
    Ok(())
}

/// A duration for people: seconds, minutes, hours or days.
fn duration(seconds: f64) -> String {
    match seconds {
        s if s < 120.0 => format!("{s:.1} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

fn validate(study: &Path, set: &[String], json: bool) -> Result<(), Failure> {
    let plan = match plan(Some(study), set) {
        Err(Failure::Invalid(message)) if json => {
            println!("{}", serde_json::json!({ "valid": false, "error": message }));
            return Err(Failure::Invalid(message));
        }
        other => other?,
    };
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&stickslip_study::validation(&plan, rayon_threads())).expect("JSON")
        );
        return Ok(());
    }
    let steps = plan.steps_per_sample();
    if let Some(c) = &plan.calibration {
        let (particles, most) = c.budget();
        println!(
            "study `{}` is valid: a calibration of {} parameter(s) and {} model(s), {particles} particles per \
             generation, at most {most} runs of {steps} steps",
            plan.study.name,
            c.params.len(),
            c.models.len(),
        );
        return Ok(());
    }
    // Under the steady-state search a run ends when it settles: the count is its cap.
    let most = match plan.study.simulation.window() {
        stickslip_dynamics::Window::Search(_) => "at most ",
        stickslip_dynamics::Window::Fixed { .. } => "",
    };
    if let Some(b) = plan.boundary_counts() {
        println!(
            "study `{}` is valid: a boundary study of {} lines ({} grid point(s) x {} replicate(s)), {} to {} runs \
             (each line's {} scan points and their probes at least, its bisections to the tolerance at most), \
             {most}{steps} steps per run",
            plan.study.name,
            b.lines,
            b.lines / b.replicates,
            b.replicates,
            b.fewest_runs * b.lines,
            b.most_runs * b.lines,
            b.scan_points,
        );
        return Ok(());
    }
    println!(
        "study `{}` is valid: {} samples ({} grid point(s) x {} replicate(s)), {most}{} steps per sample, {most}{} steps in all",
        plan.study.name,
        plan.samples(),
        plan.grid_points,
        plan.replicates,
        steps,
        plan.samples() as u128 * steps as u128
    );
    Ok(())
}

fn simulate(study: Option<&Path>, set: &[String], sample: u64, out: Option<&Path>) -> Result<(), Failure> {
    let mut plan = plan(study, set)?;
    no_calibration(&plan, "simulate")?;
    if sample >= plan.samples() {
        return Err(Failure::Invalid(format!(
            "--sample: sample {sample} does not exist: the study has samples 0 to {}",
            plan.samples() - 1
        )));
    }
    // A figure (.png or .svg), or a table (.parquet or .csv), into a directory that is
    // there: checked before the run.
    let extension = out.and_then(|p| p.extension()).map(|e| e.to_string_lossy().to_ascii_lowercase());
    let figure = matches!(extension.as_deref(), Some("png" | "svg"));
    if let Some(path) = out {
        if !figure && stickslip_study::check_table_format(path).is_err() {
            return Err(Failure::Invalid(format!(
                "--out: {}: the file must end in .parquet or .csv (the series) or .png or .svg (its figure)",
                path.display()
            )));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
            return Err(Failure::Invalid(format!(
                "--out: {} is not a directory: make it first, or write the file elsewhere",
                dir.display()
            )));
        }
        plan.timeseries = vec![sample];
    } else {
        plan.timeseries.clear();
    }
    let outcome = stickslip_study::run_sample(&plan, sample);
    let report = outcome.report(&plan);
    println!("{}", serde_json::to_string_pretty(&report).context("serialising the report")?);
    match (out, &outcome.timeseries) {
        (Some(path), Some(_)) if figure => stickslip_plot::draw_sample(&plan, &outcome, path)?,
        (Some(path), Some(ts)) => stickslip_study::write_timeseries(ts, outcome.sample, path)?,
        _ => {}
    }
    match outcome.result {
        Ok(_) => Ok(()),
        Err(reason) => Err(Failure::Other(anyhow::anyhow!("sample {sample} failed: {reason}"))),
    }
}

fn inspect(dir: &Path, json: bool) -> Result<(), Failure> {
    let results = ResultsDir::open(dir)?.0;
    if json {
        let described = stickslip_study::describe_json(&results)?;
        println!("{}", serde_json::to_string_pretty(&described).context("serialising the description")?);
    } else {
        print!("{}", stickslip_study::describe(&results)?);
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let runs_samples = matches!(
        cli.command,
        Command::Run { .. }
            | Command::Converge { .. }
            | Command::Simulate { .. }
            | Command::Plot { sample: Some(_), .. }
    );
    let lanes = match stickslip_dynamics::forced_lane_width() {
        Err(e) if runs_samples => Err(Failure::Invalid(e.to_string())),
        _ => Ok(()),
    };
    let result = lanes.and_then(|()| match &cli.command {
        Command::Run {
            study,
            set,
            out,
            threads,
            quiet,
            resume,
            force,
            shard,
            fail_fast,
            no_plot,
            journal_interval_s,
        } => run(RunArgs {
            study,
            set,
            out: out.as_deref(),
            threads: *threads,
            quiet: *quiet,
            resume: *resume,
            force: *force,
            shard: shard.as_deref(),
            fail_fast: *fail_fast,
            no_plot: *no_plot,
            journal_interval_s: *journal_interval_s,
        }),
        Command::Plot { dir, metric, sample: None } => plot(dir, metric.as_deref(), false),
        Command::Plot { dir, sample: Some(sample), .. } => plot_sample(dir, *sample),
        Command::Report { dir } => report(dir, false),
        Command::Merge { dirs, out } => merge(dirs, out.as_deref()),
        Command::Converge { dir, samples, levels, dt, threads } => converge(
            dir,
            &stickslip_study::Convergence { samples: *samples, levels: *levels, dt: *dt },
            *threads,
        ),
        Command::Design { study, set, out, threads } => design(study, set, out.as_deref(), *threads),
        Command::Export { dir, format: ExportFormat::Csv, out } => export(dir, out.as_deref()),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(*shell, &mut Cli::command(), "stickslip", &mut std::io::stdout());
            Ok(())
        }
        Command::Validate { study, set, json } => validate(study, set, *json),
        Command::Simulate { study, set, sample, out } => {
            simulate(study.as_deref(), set, *sample, out.as_deref())
        }
        Command::Inspect { dir, json } => inspect(dir, *json),
        Command::Schema => {
            println!(
                "{}",
                serde_json::to_string_pretty(&stickslip_study::schema()).expect("the schema serialises")
            );
            Ok(())
        }
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Invalid(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Signal(message, status)) => {
            eprintln!("{message}");
            ExitCode::from(status)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_progress_bar_shows_unless_quiet_off_a_terminal_or_under_ci() {
        let os = std::ffi::OsStr::new;
        assert!(progress_visible(false, true, None));
        // Issue 26: `CI=` (set, but empty) hid it.
        assert!(progress_visible(false, true, Some(os(""))));
        assert!(!progress_visible(false, true, Some(os("true"))));
        assert!(!progress_visible(false, true, Some(os("0"))));
        assert!(!progress_visible(true, true, None));
        assert!(!progress_visible(false, false, None));
    }

    #[test]
    fn the_time_left_waits_for_enough_samples_and_follows_their_rate() {
        // Issue 26: the first ETA said 37 s for a run of 6 s.
        assert_eq!(eta_text(0, 1200, 5.0), "ETA -");
        assert_eq!(eta_text(10, 1200, 5.0), "ETA -", "under 2% done");
        assert_eq!(eta_text(30, 1200, 0.5), "ETA -", "under a second");
        assert_eq!(eta_text(120, 1200, 3.0), "ETA 27.0 s");
        assert_eq!(eta_text(1, 4, 2.0), "ETA 6.0 s");
        assert_eq!(eta_text(600, 1200, 120.0), "ETA 2.0 min");
    }

    #[test]
    fn the_rate_has_the_decimals_it_needs() {
        // Issue 26: the rate showed four decimals (40.6123/s).
        assert_eq!(rate_text(203, 5.0), "40.6 samples/s");
        assert_eq!(rate_text(1, 4.0), "0.25 samples/s");
        assert_eq!(rate_text(5000, 10.0), "500 samples/s");
        assert_eq!(rate_text(0, 0.0), "- samples/s");
    }
}
