//! A minimal command line for the examples (no external parser):
//! `--paper`, `--out DIR`, `--seeds N`, `--resume`, `--serial`, `--help`,
//! and for the generic `experiment` example `--config FILE` / `--preset NAME`
//! / `--claims DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::config::Experiment;
use crate::error::ExperimentError;
use crate::presets::{Scale, preset};
use crate::report::write_report;
use crate::runner::{RunOptions, run};

/// Help text.
pub const USAGE: &str = "\
options:
  --paper      paper scale (10 seeds, 10 iterations of 2 min, 20 evaluation flights); default: quick
  --out DIR    output folder (default: the preset's, results/<name> or results/<name>_paper)
  --seeds N    use seeds 0..N instead of the preset's
  --resume     continue an interrupted run in the output folder (same configuration)
  --serial     run the jobs one after another instead of in parallel
  --config F   (example `experiment` only) run the experiment file F
  --preset P   (example `experiment` only) run preset P
  --claims D   check the paper's claims on the finished run in folder D (no training);
               prints PASS/FAIL/INCONCLUSIVE/N/A with 95 % intervals, writes D/claims.md
  --help       print this text";

/// Parsed command-line options.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CliArgs {
    /// `--paper`: paper scale.
    pub paper: bool,
    /// `--out DIR`.
    pub out: Option<PathBuf>,
    /// `--seeds N`.
    pub seeds: Option<usize>,
    /// `--resume`.
    pub resume: bool,
    /// `--serial`.
    pub serial: bool,
    /// `--help`.
    pub help: bool,
    /// `--config FILE`: an experiment file.
    pub config: Option<PathBuf>,
    /// `--preset NAME`: a preset.
    pub preset: Option<String>,
    /// `--claims DIR`: check the paper's claims on the run in `DIR`
    /// instead of training (see [`crate::claims`]).
    pub claims: Option<PathBuf>,
}

impl CliArgs {
    /// Parses arguments (without the program name). `--out=DIR` and
    /// `--seeds=N` are accepted too.
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] for an unknown flag, a missing or invalid
    /// value.
    pub fn parse<I, S>(args: I) -> Result<Self, ExperimentError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = CliArgs::default();
        let mut it = args.into_iter().map(Into::into);
        while let Some(arg) = it.next() {
            let (flag, inline) = match arg.split_once('=') {
                Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
                _ => (arg.clone(), None),
            };
            let mut value = |name: &str| -> Result<String, ExperimentError> {
                match inline.clone().or_else(|| it.next()) {
                    Some(v) if !v.is_empty() => Ok(v),
                    _ => Err(ExperimentError::Usage(format!(
                        "{name} needs a value\n{USAGE}"
                    ))),
                }
            };
            match flag.as_str() {
                "--paper" => out.paper = true,
                "--resume" => out.resume = true,
                "--serial" => out.serial = true,
                "--help" | "-h" => out.help = true,
                "--out" => out.out = Some(PathBuf::from(value("--out")?)),
                "--config" => out.config = Some(PathBuf::from(value("--config")?)),
                "--preset" => out.preset = Some(value("--preset")?),
                "--claims" => out.claims = Some(PathBuf::from(value("--claims")?)),
                "--seeds" => {
                    let v = value("--seeds")?;
                    let n: usize = v.parse().map_err(|_| {
                        ExperimentError::Usage(format!(
                            "--seeds {v}: expected a positive integer\n{USAGE}"
                        ))
                    })?;
                    if n == 0 {
                        return Err(ExperimentError::Usage(format!(
                            "--seeds 0: expected at least one seed\n{USAGE}"
                        )));
                    }
                    out.seeds = Some(n);
                }
                other => {
                    return Err(ExperimentError::Usage(format!(
                        "unknown argument `{other}`\n{USAGE}"
                    )));
                }
            }
        }
        Ok(out)
    }

    /// Parses `std::env::args()` (skipping the program name).
    ///
    /// # Errors
    /// As [`parse`](Self::parse).
    pub fn from_env() -> Result<Self, ExperimentError> {
        Self::parse(std::env::args().skip(1))
    }

    /// The preset scale.
    pub fn scale(&self) -> Scale {
        if self.paper {
            Scale::Paper
        } else {
            Scale::Quick
        }
    }

    /// Applies `--seeds` and `--out` to `experiment`.
    ///
    /// # Errors
    /// [`ExperimentError::Invalid`] for too many seeds;
    /// [`ExperimentError::Usage`] if `--claims` was given (it checks a
    /// finished run: handle it before applying flags to an experiment).
    pub fn apply(&self, mut experiment: Experiment) -> Result<Experiment, ExperimentError> {
        if let Some(dir) = &self.claims {
            return Err(ExperimentError::Usage(format!(
                "--claims {}: checks a finished run without training; use \
                 `cargo run --example experiment -- --claims DIR`",
                dir.display()
            )));
        }
        if let Some(n) = self.seeds {
            experiment = experiment.with_seed_count(n)?;
        }
        if let Some(out) = &self.out {
            experiment = experiment.with_output(out.clone());
        }
        Ok(experiment)
    }

    /// Run options: resume and serial from the flags; progress bar and
    /// policy saving on.
    pub fn run_options(&self) -> RunOptions {
        RunOptions {
            resume: self.resume,
            parallel: !self.serial,
            ..RunOptions::default()
        }
    }
}

/// The whole of a preset example: parse the command line, load preset
/// `name` at the requested scale, run it (resumable, parallel), print the
/// summary table, and write `summary.md`, `mttf.svg`, `crashes.svg` and a
/// picture of a flight of the first method's policy (first seed) into the
/// output folder. Returns the process exit code (2 for usage errors, 1 for
/// other failures).
pub fn run_preset_example(name: &str) -> ExitCode {
    let args = match CliArgs::from_env() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if args.help {
        println!("example {name}: the paper's `{name}` experiment\n{USAGE}");
        return ExitCode::SUCCESS;
    }
    if let Some(dir) = &args.claims {
        return crate::claims::run_claims_command(dir);
    }
    if args.config.is_some() || args.preset.is_some() {
        eprintln!("--config and --preset are for the `experiment` example\n{USAGE}");
        return ExitCode::from(2);
    }
    match run_preset(name, &args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// Runs preset `name` with `args` and writes its report (see
/// [`run_preset_example`]).
///
/// # Errors
/// Any error of loading, running or writing.
pub fn run_preset(name: &str, args: &CliArgs) -> Result<(), ExperimentError> {
    let p = preset(name)?;
    let experiment = args.apply(p.load(args.scale())?)?;
    let what = format!("{}, {} scale", p.figure, args.scale().name());
    run_and_report(&experiment, &what, args)
}

/// Runs `experiment` (with `args`' run options), prints the summary table
/// and writes the report files into its output folder (see
/// [`run_preset_example`]). `what` is printed after the name.
///
/// # Errors
/// Any error of running or writing.
pub fn run_and_report(
    experiment: &Experiment,
    what: &str,
    args: &CliArgs,
) -> Result<(), ExperimentError> {
    println!(
        "{} ({what}): {} methods x {} seeds x {} iterations of {} s -> {}",
        experiment.config.name,
        experiment.arms.len(),
        experiment.seeds.len(),
        experiment.iterations(),
        experiment.config.flight_time_s,
        experiment.output.display()
    );
    let report = run(experiment, &args.run_options())?;
    if report.reused > 0 {
        println!(
            "resumed: {} stored records reused, {} computed ({} mismatches)",
            report.reused, report.computed, report.resume_mismatches
        );
    }
    let picture = experiment
        .arms
        .first()
        .zip(experiment.seeds.first())
        .map(|(a, s)| (a.label.as_str(), *s));
    let out = write_report(experiment, &report.records, picture)?;
    println!("\n{}", out.summary.to_text());
    if let Some(f) = &out.flight {
        println!(
            "flight picture: {:.1} s, {:.1} m{}",
            f.flight_time_s,
            f.distance_m,
            if f.failed {
                ", ended in a crash"
            } else {
                ", reached the cap"
            }
        );
    }
    println!("wall time {:.1} s; wrote:", report.wall_time_s);
    for f in [
        experiment.output.join(crate::records::JSONL_FILE),
        experiment.output.join(crate::records::CSV_FILE),
    ]
    .iter()
    .chain(&out.files)
    {
        println!("  {}", f.display());
    }
    Ok(())
}
